// How the page names a condition. Internal.
#ifndef DRUMLAB_REPORTS_SRC_CONDITIONS_H_
#define DRUMLAB_REPORTS_SRC_CONDITIONS_H_

#include <string>

namespace drumlab::reports::internal {

// The reader's name of a condition: "15 rpm, 600 particles" for the project's condition names
// (core ConditionName: "rpm15_n600"); any other name (a user's folder) is returned as it is. The
// result is plain text: escape it for the page, quote it for gnuplot.
std::string ConditionLabel(const std::string& condition);

}  // namespace drumlab::reports::internal

#endif  // DRUMLAB_REPORTS_SRC_CONDITIONS_H_
