// The SLS instantiation of the domain job (probe, slice, check on the order-6 evaluator).
#include "domain/domain.hpp"
#include "verify/qsf_instances.hpp"

namespace domain {

namespace {
models::SlungLoad make_sls(const ModelOptions& mo) {
  models::SlungLoad s;
  try {
    for (const auto& [k, v] : mo.params) s = s.with_param(k, v);
    if (!mo.output.empty()) s = s.with_output(models::sls_output_from_string(mo.output));
  } catch (const models::ParamError& e) {
    throw InputError(e.what());
  }
  return s;
}
}  // namespace

SliceResult slice_sls(const ModelOptions& mo, const SliceOptions& opt) {
  const models::SlungLoad model = make_sls(mo);
  const Probe<models::SlungLoad, verify::kSlsJetOrder> P(model, qsf::analyze(model));
  return run_slice(P, opt);
}

CheckResult check_sls(const ModelOptions& mo, const CheckOptions& opt) {
  const models::SlungLoad model = make_sls(mo);
  const Probe<models::SlungLoad, verify::kSlsJetOrder> P(model, qsf::analyze(model));
  return run_check(P, opt);
}

nlohmann::json describe_sls(const ModelOptions& mo) {
  const models::SlungLoad model = make_sls(mo);
  const Probe<models::SlungLoad, verify::kSlsJetOrder> P(model, qsf::analyze(model));
  nlohmann::json j = describe(P);
  j["structure"] = structure_json(make_header(P, "describe"));
  return j;
}

}  // namespace domain
