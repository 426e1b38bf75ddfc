// Run under `mpiexec -n 2`: the calibration farmed out to rank 1 must give exactly the result of
// the same calibration run in one process (same points, same objective values, same best).
#include <cstdio>
#include <random>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/mpi_farm.h"
#include "standin.h"

int main() {
  using namespace drumlab;
  using namespace drumlab::calibration;
  MpiFarm farm;
  testing::StandInModel model;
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
  return same && local_calls == 0 && farm.size() == 2 ? 0 : 1;
}
