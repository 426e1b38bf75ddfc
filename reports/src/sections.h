// The report's sections, one file each (section_<id>.cpp): each turns part of the stored results
// into XHTML (with placeholders for its figures) and the figures' data and scripts. Internal.
#ifndef DRUMLAB_REPORTS_SRC_SECTIONS_H_
#define DRUMLAB_REPORTS_SRC_SECTIONS_H_

#include "drumlab/reports/results.h"
#include "section_builder.h"

namespace drumlab::reports::internal {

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

// The calibration section's part on a calibration on an emulator (calibration/emulator.json and
// the rounds' logs); nothing when the job has neither.
void AddEmulatorPart(const EmulatorResult& emulator, SectionBuilder* s);

}  // namespace drumlab::reports::internal

#endif  // DRUMLAB_REPORTS_SRC_SECTIONS_H_
