// verify/qsf_instances.hpp — the QSF engine for the shipped models, compiled once.
//
// The structure analysis and the order-6 SLS evaluator are heavy templates; including this header
// instead of instantiating them in every translation unit keeps builds fast (Drake's
// extern-template pattern). The instantiations live in verify/qsf_instances.cpp.
#pragma once

#include "models/car.hpp"
#include "models/sls.hpp"
#include "qsf/evaluator.hpp"
#include "qsf/qsfa.hpp"

namespace verify {
/// Jet orders the shipped models need (Structure::required_jet_order()).
inline constexpr int kCarJetOrder = 3;
inline constexpr int kSlsJetOrder = 6;
using CarEvaluator = qsf::QsfEvaluator<models::KinematicCar, kCarJetOrder>;
using SlsEvaluator = qsf::QsfEvaluator<models::SlungLoad, kSlsJetOrder>;
}  // namespace verify

extern template class qsf::StructureAnalyzer<models::KinematicCar>;
extern template class qsf::StructureAnalyzer<models::SlungLoad>;
extern template class qsf::QsfEvaluator<models::KinematicCar, verify::kCarJetOrder>;
extern template class qsf::QsfEvaluator<models::SlungLoad, verify::kSlsJetOrder>;
extern template qsf::Structure qsf::analyze<models::KinematicCar>(const models::KinematicCar&, qsf::AnalysisOptions);
extern template qsf::Structure qsf::analyze<models::SlungLoad>(const models::SlungLoad&, qsf::AnalysisOptions);
