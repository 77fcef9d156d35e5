#include "domain/domain.hpp"

namespace domain {

SliceResult slice_model(const ModelOptions& m, const SliceOptions& opt) {
  if (m.model == "car") return slice_car(m, opt);
  if (m.model == "sls") return slice_sls(m, opt);
  throw InputError("--model '" + m.model + "': unknown model (known: car, sls)");
}

CheckResult check_model(const ModelOptions& m, const CheckOptions& opt) {
  if (m.model == "car") return check_car(m, opt);
  if (m.model == "sls") return check_sls(m, opt);
  throw InputError("--model '" + m.model + "': unknown model (known: car, sls)");
}

nlohmann::json describe_model(const ModelOptions& m) {
  if (m.model == "car") return describe_car(m);
  if (m.model == "sls") return describe_sls(m);
  throw InputError("--model '" + m.model + "': unknown model (known: car, sls)");
}

}  // namespace domain
