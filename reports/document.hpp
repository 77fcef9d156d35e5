// reports/document.hpp — the report as a small document model, rendered twice: as Markdown
// (index.md, figures linked by relative path) and as a standalone HTML page (index.html, the
// same PNGs embedded as base64 data URIs, so the file can be mailed or archived alone).
#pragma once

#include "reports/figures.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace reports {

/// A run of inline text: plain (escaped on output), code, bold, or a link to `href`.
struct Span {
  std::string text;
  bool code = false;
  bool bold = false;
  std::string href;  ///< relative path of a linked file ("" = no link)
};
using Text = std::vector<Span>;

inline Text plain(std::string s) { return {Span{std::move(s), false, false, {}}}; }
inline Span code(std::string s) { return Span{std::move(s), true, false, {}}; }
inline Span bold(std::string s) { return Span{std::move(s), false, true, {}}; }
inline Span link(std::string s, std::string href) { return Span{std::move(s), false, false, std::move(href)}; }

struct Table {
  std::vector<std::string> header;
  std::string align;  ///< one of 'l', 'r', 'c' per column
  std::vector<std::vector<Text>> rows;
};

struct Block {
  enum class Kind { heading, paragraph, list, table, figure, preformatted } kind = Kind::paragraph;
  int level = 2;                ///< heading level
  Text text;                    ///< heading / paragraph
  std::vector<Text> items;      ///< list
  Table table;                  ///< table
  RenderedFigure figure;        ///< figure
  bool figure_rendered = true;  ///< false when gnuplot was unavailable (no image to show)
  std::string pre;              ///< preformatted
};

struct Document {
  std::string title;
  std::vector<Block> blocks;

  void heading(int level, std::string text);
  void paragraph(Text text);
  void list(std::vector<Text> items);
  void add_table(Table t);
  void figure(const RenderedFigure& f, bool rendered);
  void preformatted(std::string text);

  /// Markdown (CommonMark + GitHub tables).
  std::string markdown() const;
  /// Standalone HTML; PNGs are read from `report_dir` (the directory of index.md) and embedded.
  std::string html(const std::filesystem::path& report_dir) const;
};

/// Every relative link target in Markdown text (the (…) of [..](…) and ![..](…)), in order;
/// absolute URLs (scheme:) and in-page anchors (#…) are left out.
std::vector<std::string> markdown_links(const std::string& markdown);

}  // namespace reports
