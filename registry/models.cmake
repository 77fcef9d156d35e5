# registry/models.cmake — the shipped models, one line each: the name users type (`--model`,
# scenario "model", the model struct's `name`), the C++ type, and the header with its
# registry::ModelTrait. Adding a model is adding its line here (README "Adding a model").
# Keep the list sorted by name: it is the order of `--help` texts and messages.
qsfv_model(car        models::KinematicCar  registry/car.hpp)
qsfv_model(hexacopter models::Hexacopter    registry/hexacopter.hpp)
qsfv_model(pvtol      models::Pvtol         registry/pvtol.hpp)
qsfv_model(quadrotor  models::Quadrotor     registry/quadrotor.hpp)
qsfv_model(sls        models::SlungLoad     registry/sls.hpp)
qsfv_model(sls_pm     models::SlungLoadPointMass registry/sls_pm.hpp)
