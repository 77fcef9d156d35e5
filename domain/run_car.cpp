// The kinematic-car instantiation of the domain job.
#include "domain/domain.hpp"
#include "verify/qsf_instances.hpp"

namespace domain {

namespace {
models::KinematicCar make_car(const ModelOptions& mo) {
  if (!mo.output.empty() && mo.output != "flat")
    throw InputError("--output '" + mo.output + "': the car has one output, its flat output y = [y1, y2]");
  models::KinematicCar c;
  try {
    for (const auto& [k, v] : mo.params) c = c.with_param(k, v);
  } catch (const models::ParamError& e) {
    throw InputError(e.what());
  }
  return c;
}
}  // namespace

SliceResult slice_car(const ModelOptions& mo, const SliceOptions& opt) {
  const models::KinematicCar model = make_car(mo);
  const Probe<models::KinematicCar, verify::kCarJetOrder> P(model, qsf::analyze(model));
  return run_slice(P, opt);
}

CheckResult check_car(const ModelOptions& mo, const CheckOptions& opt) {
  const models::KinematicCar model = make_car(mo);
  const Probe<models::KinematicCar, verify::kCarJetOrder> P(model, qsf::analyze(model));
  return run_check(P, opt);
}

nlohmann::json describe_car(const ModelOptions& mo) {
  const models::KinematicCar model = make_car(mo);
  const Probe<models::KinematicCar, verify::kCarJetOrder> P(model, qsf::analyze(model));
  nlohmann::json j = describe(P);
  j["structure"] = structure_json(make_header(P, "describe"));
  return j;
}

}  // namespace domain
