#include "reports/document.hpp"

#include "reports/util.hpp"

#include <sstream>

namespace reports {

namespace fs = std::filesystem;

void Document::heading(int level, std::string text) {
  Block b;
  b.kind = Block::Kind::heading;
  b.level = level;
  b.text = plain(std::move(text));
  blocks.push_back(std::move(b));
}

void Document::paragraph(Text text) {
  Block b;
  b.kind = Block::Kind::paragraph;
  b.text = std::move(text);
  blocks.push_back(std::move(b));
}

void Document::list(std::vector<Text> items) {
  Block b;
  b.kind = Block::Kind::list;
  b.items = std::move(items);
  blocks.push_back(std::move(b));
}

void Document::add_table(Table t) {
  Block b;
  b.kind = Block::Kind::table;
  b.table = std::move(t);
  blocks.push_back(std::move(b));
}

void Document::figure(const RenderedFigure& f, bool rendered) {
  Block b;
  b.kind = Block::Kind::figure;
  b.figure = f;
  b.figure_rendered = rendered;
  blocks.push_back(std::move(b));
}

void Document::preformatted(std::string text) {
  Block b;
  b.kind = Block::Kind::preformatted;
  b.pre = std::move(text);
  blocks.push_back(std::move(b));
}

namespace {

/// Markdown code span that survives backticks in the text and pipes inside tables.
std::string md_code(const std::string& s, bool in_table) {
  std::string body;
  for (const char c : s) {
    if (c == '|' && in_table)
      body += "\\|";
    else if (c == '\n')
      body += ' ';
    else
      body += c;
  }
  const std::string ticks = body.find('`') != std::string::npos ? "``" : "`";
  const std::string pad = ticks.size() > 1 ? " " : "";
  return ticks + pad + body + pad + ticks;
}

/// Link targets: spaces and parentheses percent-encoded.
std::string md_href(const std::string& href) {
  std::string out;
  for (const char c : href) {
    if (c == ' ')
      out += "%20";
    else if (c == '(')
      out += "%28";
    else if (c == ')')
      out += "%29";
    else
      out += c;
  }
  return out;
}

std::string md_text(const Text& t, bool in_table = false) {
  std::string out;
  for (const auto& s : t) {
    std::string piece = s.code ? md_code(s.text, in_table) : md_escape(s.text);
    if (s.bold) piece = "**" + piece + "**";
    if (!s.href.empty()) piece = "[" + piece + "](" + md_href(s.href) + ")";
    out += piece;
  }
  return out;
}

std::string html_text(const Text& t) {
  std::string out;
  for (const auto& s : t) {
    std::string piece = html_escape(s.text);
    if (s.code) piece = "<code>" + piece + "</code>";
    if (s.bold) piece = "<strong>" + piece + "</strong>";
    if (!s.href.empty()) piece = "<a href=\"" + html_escape(s.href) + "\">" + piece + "</a>";
    out += piece;
  }
  return out;
}

}  // namespace

std::string Document::markdown() const {
  std::ostringstream md;
  md << "# " << md_escape(title) << "\n\n";
  for (const auto& b : blocks) {
    switch (b.kind) {
      case Block::Kind::heading:
        md << std::string(static_cast<std::size_t>(std::max(1, std::min(6, b.level))), '#') << " " << md_text(b.text)
           << "\n\n";
        break;
      case Block::Kind::paragraph:
        md << md_text(b.text) << "\n\n";
        break;
      case Block::Kind::list:
        for (const auto& it : b.items) md << "- " << md_text(it) << "\n";
        md << "\n";
        break;
      case Block::Kind::table: {
        const Table& t = b.table;
        md << "|";
        for (const auto& h : t.header) md << " " << md_escape(h) << " |";
        md << "\n|";
        for (std::size_t i = 0; i < t.header.size(); ++i) {
          const char a = i < t.align.size() ? t.align[i] : 'l';
          md << (a == 'r' ? " ---: |" : a == 'c' ? " :---: |" : " --- |");
        }
        md << "\n";
        for (const auto& row : t.rows) {
          md << "|";
          for (std::size_t i = 0; i < t.header.size(); ++i) md << " " << (i < row.size() ? md_text(row[i], true) : "") << " |";
          md << "\n";
        }
        md << "\n";
        break;
      }
      case Block::Kind::figure: {
        const RenderedFigure& f = b.figure;
        if (b.figure_rendered)
          md << "![" << md_escape(f.title) << "](" << md_href(f.png) << ")\n\n";
        else
          md << "*(figure not rendered: gnuplot was not available)*\n\n";
        md << "*" << md_escape(f.caption) << "* — [gnuplot script](" << md_href(f.script) << ") · [data]("
           << md_href(f.data) << ")";
        if (b.figure_rendered && !f.svg.empty()) md << " · [SVG](" << md_href(f.svg) << ")";
        md << "\n\n";
        break;
      }
      case Block::Kind::preformatted:
        md << "```\n" << b.pre << (b.pre.empty() || b.pre.back() == '\n' ? "" : "\n") << "```\n\n";
        break;
    }
  }
  return md.str();
}

std::string Document::html(const fs::path& report_dir) const {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" << html_escape(title)
    << "</title>\n<style>\n"
    << "body{font-family:system-ui,-apple-system,'DejaVu Sans',sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
       "color:#222;line-height:1.45}\n"
    // td.r holds numbers: nowrap keeps "2.73028e-10" on one line however narrow the table gets.
    << "table{border-collapse:collapse;margin:1em 0;font-size:0.92em}th,td{border:1px solid #ccc;padding:3px 8px;"
       "vertical-align:top}th{background:#f3f3f3}td.r{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}"
       "td.c{text-align:center}\n"
    << "code,pre{font-family:'DejaVu Sans Mono',monospace;font-size:0.9em}pre{background:#f6f6f6;padding:0.8em;"
       "overflow-x:auto}\n"
    << "figure{margin:1.5em 0}figure img{max-width:100%;border:1px solid #ddd}figcaption{font-size:0.9em;color:#444}\n"
    << "h2{border-bottom:1px solid #ddd;padding-bottom:0.2em;margin-top:2em}\n"
    << "</style>\n</head>\n<body>\n<h1>" << html_escape(title) << "</h1>\n";
  for (const auto& b : blocks) {
    switch (b.kind) {
      case Block::Kind::heading: {
        const int l = std::max(1, std::min(6, b.level));
        h << "<h" << l << ">" << html_text(b.text) << "</h" << l << ">\n";
        break;
      }
      case Block::Kind::paragraph:
        h << "<p>" << html_text(b.text) << "</p>\n";
        break;
      case Block::Kind::list:
        h << "<ul>\n";
        for (const auto& it : b.items) h << "<li>" << html_text(it) << "</li>\n";
        h << "</ul>\n";
        break;
      case Block::Kind::table: {
        const Table& t = b.table;
        h << "<table>\n<tr>";
        for (const auto& c : t.header) h << "<th>" << html_escape(c) << "</th>";
        h << "</tr>\n";
        for (const auto& row : t.rows) {
          h << "<tr>";
          for (std::size_t i = 0; i < t.header.size(); ++i) {
            const char a = i < t.align.size() ? t.align[i] : 'l';
            h << "<td" << (a == 'r' ? " class=\"r\"" : a == 'c' ? " class=\"c\"" : "") << ">"
              << (i < row.size() ? html_text(row[i]) : "") << "</td>";
          }
          h << "</tr>\n";
        }
        h << "</table>\n";
        break;
      }
      case Block::Kind::figure: {
        const RenderedFigure& f = b.figure;
        h << "<figure>\n";
        std::string png;
        if (b.figure_rendered) {
          try {
            png = read_file(report_dir / f.png);
          } catch (const std::exception&) {
            png.clear();
          }
        }
        if (!png.empty())
          h << "<img alt=\"" << html_escape(f.title) << "\" src=\"data:image/png;base64," << base64(png) << "\">\n";
        else
          h << "<p><em>(figure not rendered: gnuplot was not available)</em></p>\n";
        h << "<figcaption>" << html_escape(f.caption) << "</figcaption>\n</figure>\n";
        break;
      }
      case Block::Kind::preformatted:
        h << "<pre>" << html_escape(b.pre) << "</pre>\n";
        break;
    }
  }
  h << "</body>\n</html>\n";
  return h.str();
}

std::vector<std::string> markdown_links(const std::string& md) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while ((i = md.find("](", i)) != std::string::npos) {
    if (i > 0 && md[i - 1] == '\\') {  // an escaped ']' is text, not a link
      i += 2;
      continue;
    }
    const std::size_t start = i + 2;
    const std::size_t end = md.find(')', start);
    if (end == std::string::npos) break;
    std::string target = md.substr(start, end - start);
    i = end + 1;
    if (target.empty() || target[0] == '#' || target.find("://") != std::string::npos || target.rfind("mailto:", 0) == 0)
      continue;
    // undo md_href's percent-encoding
    std::string dec;
    for (std::size_t k = 0; k < target.size(); ++k) {
      if (target[k] == '%' && k + 2 < target.size()) {
        const std::string hex = target.substr(k + 1, 2);
        if (hex == "20") { dec += ' '; k += 2; continue; }
        if (hex == "28") { dec += '('; k += 2; continue; }
        if (hex == "29") { dec += ')'; k += 2; continue; }
      }
      dec += target[k];
    }
    out.push_back(dec);
  }
  return out;
}

}  // namespace reports
