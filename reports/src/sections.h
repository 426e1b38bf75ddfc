// The report's sections: each turns part of the stored results into XHTML (with placeholders for
// its figures) and the figures' data and scripts. Internal.
#ifndef DRUMLAB_REPORTS_SRC_SECTIONS_H_
#define DRUMLAB_REPORTS_SRC_SECTIONS_H_

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/reports/report.h"
#include "drumlab/reports/results.h"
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

// The answer first: verdict, gap before and after, λ, what was fitted and where the data came
// from (with a banner for synthetic data).
Section SummarySection(const JobResults& job);
Section MeasuredSection(const JobResults& job);
Section ComparisonSection(const JobResults& job);
Section ParticlesSection(const JobResults& job);
Section HeatSection(const JobResults& job);
Section CalibrationSection(const JobResults& job);
Section DiagnosisSection(const JobResults& job);
Section MetadataSection(const JobResults& job);

}  // namespace drumlab::reports::internal

#endif  // DRUMLAB_REPORTS_SRC_SECTIONS_H_
