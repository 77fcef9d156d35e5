// The SLS instantiation of the verification run (one TU: the order-6 evaluator is costly to compile).
#include "models/sls.hpp"
#include "verify/run_impl.hpp"

namespace verify {

RunData run_sls(const Scenario& sc, const RunOptions& opt) {
  models::SlungLoad base;
  models::SlungLoad plant = apply_params(base, sc.params, sc.source + ": params");
  plant = apply_params(plant, opt.params, "--param");
  const std::string out = opt.output.value_or(sc.output);
  try {
    plant = plant.with_output(models::sls_output_from_string(out));
  } catch (const models::ParamError& e) {
    throw InputError(std::string("output: ") + e.what());
  }
  const models::SlungLoad controller = apply_params(plant, opt.controller_params, "controller params");
  RunData run = run_model<models::SlungLoad, kSlsJetOrder>(plant, controller, sc, opt);
  run.output = out;
  return run;
}

}  // namespace verify
