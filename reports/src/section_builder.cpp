#include "section_builder.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "drumlab/core/text.h"
#include "conditions.h"

namespace drumlab::reports::internal {

std::string Escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  // The page is XHTML: a single invalid UTF-8 byte (a folder name may hold any) would make a
  // browser refuse the whole page.
  for (char c : ValidUtf8(text)) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default:
        // Control characters other than tab and newline are not allowed in XML 1.0.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r') out += "?";
        else out += c;
    }
  }
  return out;
}

std::string FigurePlaceholder(const std::string& id) { return "@@DRUMLAB_FIGURE:" + id + "@@"; }

std::string SafeName(const std::string& name) {
  std::string out;
  for (char c : name) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return out.empty() ? "unnamed" : out;
}

std::string NotAvailable(const std::string& reason) {
  return fmt::format("<p class=\"na\">not available: {}</p>\n", Escape(reason));
}

std::string Num(double v, int digits) { return FormatNumber(v, digits); }
std::string Value(double v) { return std::isfinite(v) ? Num(v) : "—"; }
std::string Value(int v) { return Num(static_cast<double>(v)); }

std::string PlusMinus(double value, double std) {
  return std::isfinite(std) ? Num(value, 4) + " ± " + Num(std, 2) : Num(value, 4);
}

std::string Pluralise(std::size_t n, const char* word) { return fmt::format("{} {}{}", n, word, n == 1 ? "" : "s"); }

std::string Dat(double v) {
  if (std::isnan(v)) return "NaN";
  return fmt::format("{:.17g}", v);
}

const char* Colour(std::size_t k) {
  static constexpr const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                             "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"};
  return kColours[k % (sizeof(kColours) / sizeof(kColours[0]))];
}

const nlohmann::json* Get(const nlohmann::json& j, const std::string& key) {
  if (!j.is_object()) return nullptr;
  auto it = j.find(key);
  return it == j.end() || it->is_null() ? nullptr : &*it;
}

double GetNumber(const nlohmann::json& j, const std::string& key) {
  const auto* v = Get(j, key);
  return v && v->is_number() ? v->get<double>() : std::numeric_limits<double>::quiet_NaN();
}

std::string GetString(const nlohmann::json& j, const std::string& key) {
  const auto* v = Get(j, key);
  return v && v->is_string() ? v->get<std::string>() : std::string();
}

namespace {

bool AllPrimitive(const nlohmann::json& v) {
  return std::all_of(v.begin(), v.end(), [](const nlohmann::json& e) { return e.is_primitive(); });
}

// Every scalar (and short numeric array) of a JSON object, flattened to dotted keys; the
// "config" entry and long arrays are left out (shown elsewhere or too long for a table).
void Flatten(const nlohmann::json& j, const std::string& prefix, int depth,
             std::vector<std::vector<std::string>>* rows) {
  if (!j.is_object()) return;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (it.key() == "config" || it.key() == "history") continue;
    if (it->is_object()) {
      if (depth > 0) Flatten(*it, key, depth - 1, rows);
    } else if (!it->is_array() || (it->size() <= 16 && AllPrimitive(*it))) {
      rows->push_back({Escape(key), Cell(&*it)});
    }
  }
}

}  // namespace

std::string Cell(const nlohmann::json* v) {
  if (!v) return "—";
  if (v->is_number()) return Num(v->get<double>());
  if (v->is_string()) return Escape(v->get<std::string>());
  if (v->is_boolean()) return v->get<bool>() ? "true" : "false";
  std::string s;
  if (v->is_array() && v->size() <= 16) {
    for (const auto& e : *v) s += (s.empty() ? "" : ", ") + Cell(&e);
    return "[" + s + "]";
  }
  if (v->is_object() && v->size() <= 16 && AllPrimitive(*v)) {
    for (auto it = v->begin(); it != v->end(); ++it) s += (s.empty() ? "" : ", ") + Escape(it.key()) + " = " + Cell(&*it);
    return s;
  }
  return Escape(v->dump());
}

std::string StoredValuesTable(const nlohmann::json& j, const std::string& title) {
  Table t;
  t.header = {"stored key", "value"};
  Flatten(j, "", 3, &t.rows);
  if (t.rows.empty()) return {};
  return fmt::format("<details><summary>{}</summary>\n{}</details>\n", Escape(title), t.Html());
}

std::string Table::Html() const {
  std::string s = fmt::format("<table class=\"{}\"{}>\n<thead><tr>", css_class,
                              id.empty() ? std::string() : fmt::format(" id=\"{}\"", id));
  for (const auto& h : header) s += "<th>" + h + "</th>";
  s += "</tr></thead>\n<tbody>\n";
  for (const auto& row : rows) {
    s += "<tr>";
    for (const auto& c : row) s += "<td>" + c + "</td>";
    s += "</tr>\n";
  }
  return s + "</tbody>\n</table>\n";
}

void MissingParts::Add(const std::string& condition, const std::string& reason) {
  for (auto& [known, conditions] : reasons_)
    if (known == reason) {
      conditions.push_back(ConditionLabel(condition));
      return;
    }
  reasons_.push_back({reason, {ConditionLabel(condition)}});
}

std::vector<std::string> MissingParts::Lines() const {
  std::vector<std::string> out;
  for (const auto& [reason, conditions] : reasons_) {
    std::string names;
    for (const auto& c : conditions) names += (names.empty() ? "" : "; ") + c;
    out.push_back(names + ": " + reason);
  }
  return out;
}

SectionBuilder::SectionBuilder(std::string id, std::string title) {
  section_.record.id = std::move(id);
  section_.record.title = std::move(title);
  section_.html = fmt::format("<section id=\"{}\">\n<h2>{}</h2>\n", section_.record.id, Escape(section_.record.title));
}

void SectionBuilder::AddHeading(const std::string& text, const std::string& id) {
  section_.html += fmt::format("<h3{}>{}</h3>\n", id.empty() ? std::string() : fmt::format(" id=\"{}\"", id),
                               Escape(text));
}

void SectionBuilder::AddTable(const Table& table, const std::string& heading) {
  if (!heading.empty()) AddHeading(heading);
  section_.html += table.Html();
}

void SectionBuilder::AddFigure(FigureSpec figure) {
  figure.section = section_.record.id;
  section_.html += FigurePlaceholder(figure.id);
  section_.figures.push_back(std::move(figure));
}

void SectionBuilder::Missing(const std::string& reason) {
  RecordMissing(reason);
  section_.html += NotAvailable(reason);
}

void SectionBuilder::Missing(const MissingParts& parts) {
  for (const auto& line : parts.Lines()) Missing(line);
}

Section SectionBuilder::Finish() {
  section_.html += "</section>\n";
  return std::move(section_);
}

Section SectionBuilder::Unavailable(const std::string& reason) {
  Missing(reason);
  return Finish();
}

}  // namespace drumlab::reports::internal
