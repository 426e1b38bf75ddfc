// calibration/emulator.json as the report reads it: the record of a calibration on an emulator
// of the DEM, written by calibration::EmulatorRunJson (calibration/emulator_calibration.h; the
// method in docs/calibration.md, "Calibration on an emulator"). Read through core/record.h, so a
// damaged file is named with the JSON path of what is wrong; keys the report does not show are
// not read.
#ifndef DRUMLAB_REPORTS_EMULATOR_FILE_H_
#define DRUMLAB_REPORTS_EMULATOR_FILE_H_

#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace drumlab::reports {

// The emulator of one output of one condition against its design: leave-one-out error and the
// design windows' own sampling noise, in the output's unit.
struct EmulatorOutputFit {
  double loo_rmse = 0.0;
  double loo_rms_standardised = 0.0;  // RMS of (held-out value - prediction) / predictive σ
  double noise_std = 0.0;             // the design windows' sampling error
  // The error the scatter from bed to bed adds against a recording ((1 + 1/K) s_b², as a σ); NaN
  // in files without beds.
  double bed_to_bed_std = std::numeric_limits<double>::quiet_NaN();
  template <class V>
  void Visit(V& v) {
    v.Field("loo_rmse", loo_rmse);
    v.Field("loo_rms_standardised", loo_rms_standardised);
    v.Field("noise_std", noise_std);
    v.Optional("bed_to_bed_std", bed_to_bed_std);
  }
};

struct EmulatorConditionFit {
  int design_points = 0;
  std::map<std::string, EmulatorOutputFit> outputs;
  template <class V>
  void Visit(V& v) {
    v.Field("design_points", design_points);
    v.Field("outputs", outputs);
  }
};

struct EmulatorDescription {
  std::vector<std::string> parameters;
  std::map<std::string, EmulatorConditionFit> conditions;
  template <class V>
  void Visit(V& v) {
    v.Field("parameters", parameters);
    v.Field("conditions", conditions);
  }
};

struct EmulatorWallTimes {
  double design_s = 0.0, fit_s = 0.0, confirmation_s = 0.0;
  template <class V>
  void Visit(V& v) {
    v.Field("design", design_s);
    v.Field("fit", fit_s);
    v.Field("confirmation", confirmation_s);
  }
};

// The posterior of the mechanical parameters and λ from the ensemble sampler on the emulator.
struct EmulatorPosterior {
  std::vector<std::string> names;  // mechanical parameters, then λ (or lambda_<condition>)
  std::vector<double> mean, std, map;
  std::vector<double> quantiles_percent;         // 2.5, 16, 50, 84, 97.5
  std::vector<std::vector<double>> quantiles;    // per name, one per quantiles_percent
  std::vector<std::vector<double>> chain;        // thinned samples, one value per name; absent in older files
  double acceptance = std::numeric_limits<double>::quiet_NaN();
  int walkers = 0, steps = 0, burn_in = 0;
  std::string warning;
  template <class V>
  void Visit(V& v) {
    v.Field("names", names);
    v.Field("mean", mean);
    v.Field("std", std);
    v.Field("map", map);
    v.Field("quantiles_percent", quantiles_percent);
    v.Field("quantiles", quantiles);
    v.Optional("chain", chain);
    v.Optional("acceptance", acceptance);
    v.Optional("walkers", walkers);
    v.Optional("steps", steps);
    v.Optional("burn_in", burn_in);
    v.Optional("warning", warning);
  }
};

// One emulated output at a round's confirmation point: the DEM's value against the emulator's.
struct EmulatorConfirmationRow {
  std::string condition, output;
  double dem = 0.0, dem_std = 0.0, emulator = 0.0, emulator_std = 0.0, z = 0.0;
  template <class V>
  void Visit(V& v) {
    v.Field("condition", condition);
    v.Field("output", output);
    v.Field("dem", dem);
    v.Field("dem_std", dem_std);
    v.Field("emulator", emulator);
    v.Field("emulator_std", emulator_std);
    v.Field("z", z);
  }
};

struct EmulatorConfirmation {
  double max_abs_z = 0.0;
  bool passed = false;
  std::vector<EmulatorConfirmationRow> rows;
  template <class V>
  void Visit(V& v) {
    v.Field("max_abs_z", max_abs_z);
    v.Field("passed", passed);
    v.Field("rows", rows);
  }
};

struct EmulatorFile {
  int rounds = 0;
  int design_points_per_condition = 0;
  int dem_windows_per_condition = 0;  // design and confirmation windows
  EmulatorWallTimes wall_s;
  EmulatorDescription emulator;
  EmulatorPosterior posterior;
  std::vector<EmulatorConfirmation> confirmations;  // one per round
  // The bound every output's |z| had to stay within ([emulator] confirm_z); NaN in files that do
  // not store it.
  double confirm_z = std::numeric_limits<double>::quiet_NaN();
  template <class V>
  void Visit(V& v) {
    v.Field("rounds", rounds);
    v.Field("design_points_per_condition", design_points_per_condition);
    v.Field("dem_windows_per_condition", dem_windows_per_condition);
    v.Field("wall_s", wall_s);
    v.Field("emulator", emulator);
    v.Field("posterior", posterior);
    v.Field("confirmations", confirmations);
    v.Optional("confirm_z", confirm_z);
  }
};

// The shape checks the types cannot express (one quantile row per name, one value per name in
// every sample, ...): "" or what is wrong, as "posterior.quantiles: 3 rows for 4 names".
std::string CheckEmulatorFile(const EmulatorFile& file);

}  // namespace drumlab::reports

#endif  // DRUMLAB_REPORTS_EMULATOR_FILE_H_
