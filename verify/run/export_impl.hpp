// verify/run/export_impl.hpp — export_model<Model> (verify/run/export.hpp), instantiated per model.
#pragma once

#include "core/build_info.hpp"
#include "core/files.hpp"
#include "core/text.hpp"
#include "qsf/export.hpp"
#include "verify/run/export.hpp"
#include "verify/run/run_impl.hpp"

#include <filesystem>

namespace verify {

/// "chain 0: -1, -2; chain 1: …" (the designed poles, for the files' header comment).
inline std::string poles_text(const RunData& run) {
  std::string s;
  for (std::size_t i = 0; i < run.poles.size(); ++i) {
    s += (i ? "; chain " : "chain ") + std::to_string(i) + ":";
    for (const auto& p : run.poles[i]) s += " " + core::fmt_g(p.real()) + (p.imag() ? (p.imag() > 0 ? "+" : "") + core::fmt_g(p.imag()) + "i" : "");
  }
  return s;
}

template <typename Model>
ExportResult export_model(const Scenario& sc, const RunOptions& opt, const ExportRequest& req) {
  using Trait = registry::ModelTrait<Model>;
  const Model controller = loop_models<Model>(sc, opt).controller;
  RunData run;
  const auto ev = make_evaluator(run, controller, sc, opt);
  qsf::ExportOptions o;
  o.output_name = Trait::output_name(controller);
  o.single = req.single;
  o.version = std::string(QSFV_VERSION) + " (" + core::git_describe() + ")";
  o.provenance = {"scenario: " + sc.source, "poles: " + poles_text(run), "command: " + req.command_line};
  for (const auto& c : Trait::states()) o.states.push_back(c.name + " [" + c.unit + "]");
  for (const auto& c : Trait::inputs()) o.inputs.push_back(c.name + " [" + c.unit + "]");
  qsf::ExportedQsf ex;
  try {
    ex = qsf::export_c(ev, o);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("--export: ") + e.what());
  } catch (const std::domain_error& e) {
    throw InputError(std::string("--export") + (req.single ? "-float" : "") + ": " + e.what());
  }
  core::OutputDir dir(req.dir, "--export");
  ExportResult r{ex.stem, dir.file(ex.stem + ".h").string(), dir.file(ex.stem + ".c").string(), ex.operations,
                 ex.transcendental, ex.nyd, ex.nz};
  dir.stage(r.header_path, ex.header);
  dir.stage(r.source_path, ex.source);
  dir.commit();
  return r;
}

}  // namespace verify
