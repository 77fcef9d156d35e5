// reports/util.hpp — small helpers shared by the report modules: the input-error type (exit 2),
// atomic file writes, number formatting, escaping for Markdown / HTML, base64.
#pragma once

#include "core/errors.hpp"
#include "core/text.hpp"

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace reports {

/// Bad input or usage: a file that is missing, unreadable, of an unsupported format or
/// inconsistent; a malformed baseline. The message names the file (and where in it).
/// The `report` command exits with status 2 on it.
using core::InputError;

/// core::write_file_atomic (a unique hidden temporary beside `path`, renamed over it) after
/// creating missing parent directories. @throws core::IoError naming the path (std::runtime_error
/// when a parent directory cannot be created).
void write_file_atomic(const std::filesystem::path& path, std::string_view content);

/// The whole content of a file. @throws InputError naming the path if it cannot be read.
std::string read_file(const std::filesystem::path& path);

/// Renames `from` over `to`. @throws std::runtime_error naming both on failure.
void rename_file(const std::filesystem::path& from, const std::filesystem::path& to);

using core::fmt_g;  // core/text.hpp

/// Standard base64 (RFC 4648, with padding) of a byte string.
std::string base64(std::string_view bytes);

/// Escapes text for a Markdown paragraph or table cell: backslash-escapes the characters
/// that Markdown would interpret (\ ` * _ [ ] < > | #), and replaces newlines by spaces.
std::string md_escape(std::string_view text);

/// Escapes text for HTML element content and attribute values (& < > ").
std::string html_escape(std::string_view text);

/// A file/directory name made of [A-Za-z0-9._-] only (other characters become '-').
std::string safe_name(std::string_view text);

}  // namespace reports
