#include "verify/run/export.hpp"

#include "core/errors.hpp"
#include "registry/registry.hpp"

namespace verify {

ExportResult export_scenario(const Scenario& sc, const RunOptions& opt, const ExportRequest& req) {
  return registry::visit_model(
      sc.model, [&]<typename Model>(std::type_identity<Model>) { return export_model<Model>(sc, opt, req); },
      core::field_where(sc.source, "model"));
}

}  // namespace verify
