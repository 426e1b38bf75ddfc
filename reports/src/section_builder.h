// What every section of the page is built with: the scaffold (the <section> with its heading,
// "not available" boxes, the figures as placeholders, the closing tag), tables, and the number and
// JSON-value formatting of the tables and data files. Internal.
#ifndef DRUMLAB_REPORTS_SRC_SECTION_BUILDER_H_
#define DRUMLAB_REPORTS_SRC_SECTION_BUILDER_H_

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/reports/report.h"
#include "figures.h"

namespace drumlab::reports::internal {

struct Section {
  SectionRecord record;
  std::string html;  // the <section> element; figures appear as FigurePlaceholder(id)
  std::vector<FigureSpec> figures;
};

// XHTML text and attribute escaping (valid UTF-8, no markup, no control characters): every string
// from data or file names reaching the page goes through it.
std::string Escape(const std::string& text);
std::string FigurePlaceholder(const std::string& id);
// File-name-safe form of a condition name.
std::string SafeName(const std::string& name);

// A "not available: reason" box.
std::string NotAvailable(const std::string& reason);

// Table and caption numbers (FormatNumber), "—" for a stored non-finite value (null in the file).
std::string Num(double v, int digits = 6);
std::string Value(double v);
std::string Value(int v);
// "0.2414 ± 0.0028", or the value alone when σ is not known.
std::string PlusMinus(double value, double std);
std::string Pluralise(std::size_t n, const char* word);
// Data-file number: full precision so the figure shows exactly the stored values.
std::string Dat(double v);
// The k-th colour of the figures' series.
const char* Colour(std::size_t k);

// Key lookup in a JSON object, tolerant of the value being absent or of another type.
const nlohmann::json* Get(const nlohmann::json& j, const std::string& key);
double GetNumber(const nlohmann::json& j, const std::string& key);  // NaN when absent
std::string GetString(const nlohmann::json& j, const std::string& key);  // "" when absent
// A stored value as shown in a table: numbers formatted, strings escaped, "—" when absent.
std::string Cell(const nlohmann::json* v);
// Every scalar (and short array) of a JSON object as a collapsed table of dotted keys; "" when
// it holds none.
std::string StoredValuesTable(const nlohmann::json& j, const std::string& title);

struct Table {
  std::vector<std::string> header;             // already escaped (may hold markup)
  std::vector<std::vector<std::string>> rows;  // cells already escaped (may hold markup)
  std::string css_class = "data";
  std::string id;
  std::string Html() const;
};

// The reasons a section shows nothing for some conditions, one box per distinct reason naming
// every condition it applies to: four replayed conditions make one box, not four.
class MissingParts {
 public:
  void Add(const std::string& condition, const std::string& reason);
  // "15 rpm, 600 particles; 55 rpm, ...: reason", one line per reason.
  std::vector<std::string> Lines() const;

 private:
  std::vector<std::pair<std::string, std::vector<std::string>>> reasons_;
};

// One section of the page, built in reading order:
//   SectionBuilder s("heat", "Heat generation ...");
//   if (nothing) return s.Unavailable("simulations: " + reason);
//   s.AddFigure(std::move(figure));  s.AddTable(table);  s.Missing(reason);
//   return s.Finish();
class SectionBuilder {
 public:
  SectionBuilder(std::string id, std::string title);

  const std::string& id() const { return section_.record.id; }
  bool has_figures() const { return !section_.figures.empty(); }

  // Markup appended as it is (the caller has escaped what came from data).
  void Add(const std::string& html) { section_.html += html; }
  // An <h3> heading (escaped here), with an id when given.
  void AddHeading(const std::string& text, const std::string& id = {});
  // An <h3> heading followed by the table; no heading when empty.
  void AddTable(const Table& table, const std::string& heading = {});
  // The figure's placeholder here; the figure belongs to this section.
  void AddFigure(FigureSpec figure);
  // A "not available: reason" box, also listed in the section's record.
  void Missing(const std::string& reason);
  void Missing(const MissingParts& parts);
  // Only lists the reason in the record: the caller places its box (NotAvailable) itself.
  void RecordMissing(const std::string& reason) { section_.record.missing.push_back(reason); }
  void SetAvailable(bool available = true) { section_.record.available = available; }

  // Closes the section.
  Section Finish();
  // The section with nothing to show but why.
  Section Unavailable(const std::string& reason);

 private:
  Section section_;
};

}  // namespace drumlab::reports::internal

#endif  // DRUMLAB_REPORTS_SRC_SECTION_BUILDER_H_
