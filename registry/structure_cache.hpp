// registry/structure_cache.hpp — the QSFA structure of a model, analysed once per process.
//
// qsf::analyze takes ~12 ms for the SLS (randomized generic points, jets of order 12). verify
// analyses the controller model of every run and gain_opt runs every scenario of every candidate,
// so the analysis used to cost ~2.4 % of a verify run and ~25 ms per gain_opt candidate. The
// structure depends only on the model's parameter values and output, which form the key here.
// Thread-safe (gain_opt evaluates scenarios in OpenMP threads).
#pragma once

#include "qsf/qsfa.hpp"
#include "registry/trait.hpp"

#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace registry {

template <typename Model>
qsf::Structure cached_structure(const Model& model) {
  std::vector<double> key_params;
  for (const auto& p : model.params()) key_params.push_back(p.second);
  std::string output;
  if constexpr (requires { ModelTrait<Model>::output_name(model); }) output = ModelTrait<Model>::output_name(model);
  auto key = std::make_pair(std::move(output), std::move(key_params));
  static std::mutex mu;
  static std::map<decltype(key), qsf::Structure> cache;
  {
    const std::lock_guard<std::mutex> lock(mu);
    auto it = cache.find(key);
    if (it != cache.end()) return it->second;
  }
  qsf::Structure S = qsf::analyze(model);  // outside the lock: threads may analyse the same key once each
  const std::lock_guard<std::mutex> lock(mu);
  if (cache.size() < 256) cache.emplace(std::move(key), S);  // bounded: parameter sweeps stay small
  return S;
}

}  // namespace registry
