#include "verify/qsf_instances.hpp"

template class qsf::StructureAnalyzer<models::KinematicCar>;
template class qsf::StructureAnalyzer<models::SlungLoad>;
template class qsf::QsfEvaluator<models::KinematicCar, verify::kCarJetOrder>;
template class qsf::QsfEvaluator<models::SlungLoad, verify::kSlsJetOrder>;
template qsf::Structure qsf::analyze<models::KinematicCar>(const models::KinematicCar&, qsf::AnalysisOptions);
template qsf::Structure qsf::analyze<models::SlungLoad>(const models::SlungLoad&, qsf::AnalysisOptions);
