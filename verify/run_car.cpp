// The kinematic-car instantiation of the verification run.
#include "models/car.hpp"
#include "verify/run_impl.hpp"

namespace verify {

RunData run_car(const Scenario& sc, const RunOptions& opt) {
  models::KinematicCar plant = apply_params(models::KinematicCar{}, sc.params, sc.source + ": params");
  plant = apply_params(plant, opt.params, "--param");
  const models::KinematicCar controller = apply_params(plant, opt.controller_params, "controller params");
  RunData run = run_model<models::KinematicCar, kCarJetOrder>(plant, controller, sc, opt);
  run.output = "flat";
  return run;
}

}  // namespace verify
