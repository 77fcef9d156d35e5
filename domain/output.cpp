#include "domain/output.hpp"

#include "core/clock.hpp"
#include "core/files.hpp"
#include "core/h5io.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace domain {

void write_header(core::h5::Writer& w, const Header& h) {
  w.attr("/", "format", "qsfv-domain/1");
  w.attr("/", "model", h.model);
  w.attr("/", "output", h.output);
  w.attr("/", "mode", h.mode);
  w.attr("/", "qsfv_version", QSFV_VERSION);
  w.attr("/", "created", core::iso8601_now());
  for (const auto& [k, v] : h.params) w.attr("/params", k, v);
  std::string names;
  for (const auto& c : h.conditions) {
    names += (names.empty() ? "" : ",") + c.name;
    w.attr("/conditions", "description_" + c.name, c.description);
    w.attr("/conditions", "source_" + c.name, c.source);
    w.attr("/conditions", "kind_" + c.name, c.kind);
    w.attr("/conditions", "threshold_" + c.name, c.threshold);
    w.attr("/conditions", "eps_" + c.name, c.eps);
    w.attr("/conditions", "thesis_" + c.name, c.thesis ? 1 : 0);
  }
  w.attr("/conditions", "names", names);
  if (!h.orders.empty()) {
    w.attr("/structure", "r0", std::span<const int>(h.r0));
    w.attr("/structure", "orders", std::span<const int>(h.orders));
    w.attr("/structure", "independent", std::span<const int>(h.independent));
    w.attr("/structure", "pivot_inputs", std::span<const int>(h.pivot_inputs));
    w.attr("/structure", "free_inputs", std::span<const int>(h.free_inputs));
    w.attr("/structure", "zero_dynamics_dim", h.zero_dynamics_dim);
    w.attr("/structure", "full_linearization", h.full_linearization ? 1 : 0);
  }
}

nlohmann::json structure_json(const Header& h) {
  return {{"r0", h.r0},
          {"orders", h.orders},
          {"independent_outputs", h.independent},
          {"pivot_inputs", h.pivot_inputs},
          {"free_inputs", h.free_inputs},
          {"zero_dynamics_dim", h.zero_dynamics_dim},
          {"full_linearization", h.full_linearization}};
}

void write_json(const std::string& path, const nlohmann::json& j) { core::write_file_atomic(path, j.dump(2) + "\n"); }

std::string file_token(const std::string& s) {
  std::string t = s;
  for (char& c : t)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.')) c = '_';
  return t;
}

}  // namespace domain
