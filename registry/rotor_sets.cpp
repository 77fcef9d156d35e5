// registry/rotor_sets.cpp — the shipped airframes' rotor sets, built once here: a rotor set's
// mixer comes from Eigen's inverse (the Iris) or complete orthogonal decomposition (PX4's
// pseudo-inverse), whose instantiation cost every file that includes a trait header otherwise.
#include "registry/hexacopter.hpp"
#include "registry/rotorcraft.hpp"

#include "models/rotors.hpp"

namespace registry {

const models::RotorSet<4>& rotorcraft::iris_rotors() {
  static const models::RotorConfig iris{};
  static const models::RotorSet<4> set = models::RotorSet<4>::from_mixer(iris.K_P, iris.S);
  return set;
}

models::RotorSet<6> hexacopter::hex_x_rotors() {
  Eigen::Matrix<double, 2, 6> P;
  P << 0.0, 0.0, 0.238, -0.238, 0.238, -0.238,  // x (forward) [m]
      0.275, -0.275, -0.1375, 0.1375, 0.1375, -0.1375;  // y (right) [m]
  models::RotorVector<6> km;
  km << -0.05, 0.05, -0.05, 0.05, 0.05, -0.05;
  return models::px4_rotor_set<6>(P, km, 5.0);
}

}  // namespace registry
