// Run under `mpiexec -n 2`: the calibration farmed out to rank 1 must give exactly the result of
// the same calibration run in one process (same points, same objective values, same best); an
// emulator design farmed over the ranks keeps each (point, condition) on its own: a blow-up in one
// condition leaves the point's other conditions in the design, and is stored, so a second
// EvaluateDesign farms nothing.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/emulator_calibration.h"
#include "drumlab/calibration/mpi_farm.h"
#include "drumlab/core/errors.h"
#include "standin.h"

namespace {

using namespace drumlab;
using namespace drumlab::calibration;

// The stand-in drum blows up at 55 rpm above a restitution of 0.8 (in one condition only).
struct BlowsUpAt55 : testing::StandInModel {
  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& c,
                             const solver::EffectsConfig& effects) override {
    if (c.rpm > 50.0 && testing::Coefficient(theta, "restitution", 0.6) > 0.8) {
      throw SimulationFailure("particle overlap above the limit (stand-in blow-up)");
    }
    return StandInModel::Evaluate(theta, c, effects);
  }
};

// Counts the tasks rank 0 hands to the farm.
struct CountingRunner : BatchRunner {
  explicit CountingRunner(MpiFarm* f) : farm(f) {}
  std::vector<std::vector<TaskOutcome>> RunTasks(const Problem& problem,
                                                 const std::vector<std::vector<double>>& points) override {
    tasks += static_cast<int>(points.size() * problem.data.size());
    return farm->RunTasks(problem, points);
  }
  int Slots() const override { return farm->Slots(); }
  MpiFarm* farm;
  int tasks = 0;
};

}  // namespace

int main() {
  MpiFarm farm;
  BlowsUpAt55 model;
  Problem problem;
  std::mt19937_64 rng(5);
  MechanicalParameters truth;
  truth.values["contact.particle_particle.dynamic_friction"] = 0.42;
  truth.values["contact.particle_particle.restitution"] = 0.72;
  for (double rpm : {15.0, 55.0}) {
    Condition c{ConditionName(rpm, 800), rpm, 800, testing::PaperTimes()};
    const auto mech = testing::Mechanics(truth, c);
    ConditionData d = MakeConditionData(testing::SynthCurve(mech, {}, 0.25, c, rng), TargetsSpec{});
    d.observables.push_back(Observable{"dynamic_angle_deg", mech.angle_deg, 0.3});
    d.observables.push_back(Observable{"fraction_in_flight", mech.flight_fraction, 0.004});
    problem.data.push_back(d);
  }
  problem.parameters = {FittedParameter{"dynamic_friction", {"contact.particle_particle.dynamic_friction"}, 0.1, 0.9, 0.5},
                        FittedParameter{"restitution", {"contact.particle_particle.restitution"}, 0.2, 0.95, 0.5}};
  problem.model = &model;
  if (farm.rank() > 0) {
    farm.Serve(problem);
    std::printf("rank %d served %d condition evaluations\n", farm.rank(), model.calls.load());
    return model.calls.load() > 0 ? 0 : 1;
  }
  Options options;
  options.screen_points = 8;
  options.max_evaluations = 60;
  options.threads = 1;
  options.runner = &farm;
  Summary farmed;
  Calibrate(options, problem, &farmed);

  // The design, farmed: 8 Sobol points on both conditions.
  const std::filesystem::path store =
      std::filesystem::temp_directory_path() / ("drumlab_mpi_farm_design_" + std::to_string(getpid()));
  std::filesystem::remove_all(store);
  CountingRunner counting(&farm);
  EmulatorOptions design;
  design.design_points = 8;
  design.store = WindowStore(store);
  design.runner = &counting;
  const std::vector<std::vector<double>> points = DesignPoints(design, problem.parameters, 0, {});
  int blow_ups = 0;
  for (const auto& x : points) blow_ups += x[1] > 0.8;
  std::vector<ConditionDesign> designs, again;
  EvaluateDesign(design, problem.data, problem.parameters, &model, {}, points, &designs);
  const int first_tasks = counting.tasks;
  EvaluateDesign(design, problem.data, problem.parameters, &model, {}, points, &again);
  std::filesystem::remove_all(store);
  const bool design_ok = blow_ups > 0 && first_tasks == 16 && counting.tasks == first_tasks &&
                         designs.size() == 2 && designs[0].x.size() == points.size() &&
                         designs[1].x.size() == points.size() - static_cast<std::size_t>(blow_ups) &&
                         again.size() == 2 && again[0].x == designs[0].x && again[1].x == designs[1].x;
  std::printf("design: %zu points, %d blow up at 55 rpm; 15 rpm kept %zu, 55 rpm %zu; tasks farmed %d, then %d -> %s\n",
              points.size(), blow_ups, designs.empty() ? 0 : designs[0].x.size(),
              designs.size() < 2 ? 0 : designs[1].x.size(), first_tasks, counting.tasks - first_tasks,
              design_ok ? "ok" : "WRONG");
  farm.StopWorkers();
  const int local_calls = model.calls.load();
  options.runner = nullptr;
  Summary serial;
  Calibrate(options, problem, &serial);
  const bool same = farmed.best_x == serial.best_x && farmed.objective == serial.objective &&
                    farmed.evaluations == serial.evaluations && farmed.uncertainty.std == serial.uncertainty.std;
  std::printf("farmed: %d evaluations, objective %.6g, mu_k %.6f, e %.6f (rank 0 ran %d conditions itself)\n",
              farmed.evaluations, farmed.objective, farmed.best_x[0], farmed.best_x[1], local_calls);
  std::printf("serial: %d evaluations, objective %.6g -> %s\n", serial.evaluations, serial.objective,
              same ? "identical" : "DIFFERENT");
  return same && design_ok && local_calls == 0 && farm.size() == 2 ? 0 : 1;
}
