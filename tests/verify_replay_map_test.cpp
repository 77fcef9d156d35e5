// Logs as people have them (verify --replay LOG --columns MAP --time-unit UNIT):
//   EulerOfQuaternionIsTheModelsRotation  the ZYX angles of q give back R(q) = R3(ψ)R2(θ)R1(φ)
//                                         (matrices multiplied out here), for q, −q and 3q
//   YawIsUnwrappedAlongTheLog             ψ through ±π stays continuous (a wrap is not a turn)
//   ColumnMapAndMicroseconds              the exact car loop, columns renamed and shuffled, time
//                                         in µs: agreement to rounding; a swapped map fails it
//   Ulog2csvDirectoryOfTheQuadrotor       the exact quadrotor loop written as ulog2csv's topics
//                                         (µs, quaternion, normalized setpoints, topics at other
//                                         rates and starts) through the shipped example map:
//                                         agreement to rounding; swapped torques fail it
//   BadMaps                               exit-2 messages naming the map field or file
#include "test_util.hpp"
#include "verify/replay/replay.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cstdio>
#include <fstream>
#include <random>

namespace {

namespace fs = std::filesystem;
using qsfv_test::input_error;

/// A directory of its own inside the test's temporary directory (removed with it).
struct Dir {
  Dir(const qsfv_test::TempDir& root, const std::string& name) : p(root.p / name) { fs::create_directories(p); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream((p / name).string()) << text;
    return (p / name).string();
  }
  std::string write(const std::string& name, const char* text) const { return write(name, std::string(text)); }
  std::string write(const std::string& name, const nlohmann::json& j) const { return write(name, j.dump(2)); }
  fs::path p;
};

Eigen::Matrix3d rot_zyx(double phi, double theta, double psi) {
  return (Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

/// q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ) as (w, x, y, z), by the Hamilton product written out.
std::array<double, 4> quat_zyx(double phi, double theta, double psi) {
  const double cr = std::cos(phi / 2), sr = std::sin(phi / 2), cp = std::cos(theta / 2), sp = std::sin(theta / 2),
               cy = std::cos(psi / 2), sy = std::sin(psi / 2);
  return {cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr, cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr};
}

Eigen::Matrix3d rot_of(const std::array<double, 4>& q) {
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
}

TEST(ReplayMap, EulerOfQuaternionIsTheModelsRotation) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> a(-M_PI, M_PI), b(-1.5, 1.5);
  double worst = 0;
  for (int i = 0; i < 2000; ++i) {
    const double phi = a(rng), theta = b(rng), psi = a(rng);
    const auto q = quat_zyx(phi, theta, psi);
    ASSERT_LT((rot_of(q) - rot_zyx(phi, theta, psi)).norm(), 1e-14);  // the quaternion is the rotation
    for (double s : {1.0, -1.0, 3.0}) {
      const auto e = verify::euler_zyx_of_quaternion({s * q[0], s * q[1], s * q[2], s * q[3]});
      worst = std::max(worst, (rot_zyx(e[0], e[1], e[2]) - rot_zyx(phi, theta, psi)).norm());
      EXPECT_NEAR(e[0], phi, 1e-9);
      EXPECT_NEAR(e[1], theta, 1e-9);
      EXPECT_NEAR(e[2], psi, 1e-9);
    }
  }
  std::printf("ZYX Euler of 2000 quaternions: worst |R(euler) - R(q)| = %.3g\n", worst);
  EXPECT_LT(worst, 1e-13);
}

/// A log of `n` states and `m` inputs as CSV text with the given header and rows.
std::string csv(const std::vector<std::string>& header, const std::vector<std::vector<double>>& rows) {
  std::string s;
  for (std::size_t i = 0; i < header.size(); ++i) s += (i ? "," : "") + header[i];
  s += "\n";
  char buf[40];
  for (const auto& r : rows) {
    for (std::size_t i = 0; i < r.size(); ++i) std::snprintf(buf, sizeof buf, "%s%.17g", i ? "," : "", r[i]), s += buf;
    s += "\n";
  }
  return s;
}

const std::vector<std::string> kQuadStates{"px", "py", "pz", "phi", "theta", "psi", "vx", "vy", "vz", "omega1", "omega2", "omega3"};
const std::vector<std::string> kQuadInputs{"thrust", "tau1", "tau2", "tau3"};

TEST(ReplayMap, YawIsUnwrappedAlongTheLog) {
  const qsfv_test::TempDir root;
  const Dir dir(root, "unwrap");
  std::vector<std::vector<double>> rows;
  for (int k = 0; k <= 10; ++k) {
    const double psi = 2.9 + 0.06 * k;  // through π at k ≈ 4
    const auto q = quat_zyx(0.1, -0.2, psi);
    rows.push_back({0.1 * k, q[0], q[1], q[2], q[3], 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0});
  }
  std::vector<std::string> h{"t", "qw", "qx", "qy", "qz"};
  for (const auto& s : kQuadStates)
    if (s != "phi" && s != "theta" && s != "psi") h.push_back(s);
  for (const auto& u : kQuadInputs) h.push_back(u);
  const std::string path = dir.write("yaw.csv", csv(h, rows));
  verify::LogMap map;
  map.quaternion = verify::QuaternionRef{{verify::ColumnRef{"", "qw"}, {"", "qx"}, {"", "qy"}, {"", "qz"}}, {"phi", "theta", "psi"}};
  const verify::FlightLog log = verify::load_flight_log(path, kQuadStates, kQuadInputs, map);
  for (int k = 0; k <= 10; ++k) {
    EXPECT_NEAR(log.x(k, 5), 2.9 + 0.06 * k, 1e-12) << "k = " << k;  // not 2.9 + 0.06 k − 2π after π
    EXPECT_NEAR(log.x(k, 3), 0.1, 1e-12);
    EXPECT_NEAR(log.x(k, 4), -0.2, 1e-12);
  }
}

/// The exact car thesis circle as a CSV of renamed, shuffled columns with time in µs and a column
/// the map does not use; `swap` exchanges the two inputs' columns in the map (the planted defect).
verify::ReplayResult car_renamed(const Dir& dir, const verify::RunData& exact, bool swap) {
  std::vector<std::vector<double>> rows;
  for (Eigen::Index k = 0; k < exact.x.rows(); k += 4)
    rows.push_back({exact.u(k, 1), exact.x(k, 2), std::round(exact.t[static_cast<std::size_t>(k)] * 1e6), exact.x(k, 0), 42.0,
                    exact.x(k, 1), exact.u(k, 0), exact.x(k, 3)});
  const std::string path = dir.write("car-log.csv", csv({"steer_rate", "heading", "time_us", "east", "battery", "north", "speed", "steer"}, rows));
  verify::LogMap map = verify::parse_log_map(std::string("t=time_us,y1=east,y2=north,theta=heading,phi=steer,") +
                                             (swap ? "v=steer_rate,gamma_phi=speed" : "v=speed,gamma_phi=steer_rate"));
  map.time_unit = "us";
  return verify::replay_log(verify::builtin_scenario("car", "thesis-circle"), path, {}, map);
}

TEST(ReplayMap, ColumnMapAndMicroseconds) {
  const qsfv_test::TempDir root;
  const Dir dir(root, "car-map");
  const verify::RunData exact = verify::run_scenario(verify::builtin_scenario("car", "thesis-circle"), {});
  const verify::ReplayResult good = car_renamed(dir, exact, false);
  std::printf("car, renamed columns, us: agreement %.3g over %ld samples\n", good.checks[0].value, good.samples);
  EXPECT_EQ(good.samples, (exact.x.rows() + 3) / 4);
  EXPECT_TRUE(good.checks[0].pass) << good.checks[0].detail;
  EXPECT_LT(good.checks[0].value, 1e-9);  // µs rounding of t moves y_d(t) by < 1e-6 s × |ẏ_d|
  EXPECT_NEAR(good.run.t.back(), exact.t[static_cast<std::size_t>((exact.x.rows() - 1) / 4 * 4)], 1e-6);
  ASSERT_EQ(good.run.u_qsf.rows(), good.samples);  // the run file's /u_qsf
  const verify::ReplayResult bad = car_renamed(dir, exact, true);
  std::printf("car, swapped v and gamma_phi in the map: agreement %.3g\n", bad.checks[0].value);
  EXPECT_FALSE(bad.checks[0].pass);
  EXPECT_GT(bad.checks[0].value, 1.0);
}

/// The exact quadrotor figure 8 as ulog2csv would write it: per topic `log_<topic>_0.csv` with
/// timestamp [µs]; attitude published 100 µs before each control step, position starting two
/// steps late (those control samples are dropped), setpoints normalized by the map's scales.
void write_quad_topics(const Dir& dir, const verify::RunData& r, const nlohmann::json& map, bool swap_torques) {
  std::vector<std::vector<double>> pos, att, rate, thrust, torque;
  const auto col = [&](const char* name) { return map["columns"][name]; };
  const double ts = col("thrust")["scale"].get<double>(), t1 = col("tau1")["scale"].get<double>(), t2 = col("tau2")["scale"].get<double>(),
               t3 = col("tau3")["scale"].get<double>();
  for (Eigen::Index k = 0; k < r.x.rows(); ++k) {
    const double us = std::round(r.t[static_cast<std::size_t>(k)] * 1e6);
    if (k >= 2) pos.push_back({us, r.x(k, 0), r.x(k, 1), r.x(k, 2), r.x(k, 6), r.x(k, 7), r.x(k, 8), 0.0});
    const auto q = quat_zyx(r.x(k, 3), r.x(k, 4), r.x(k, 5));
    att.push_back({us - 100, q[0], q[1], q[2], q[3]});
    rate.push_back({us, r.x(k, 9), r.x(k, 10), r.x(k, 11)});
    if (k % 2) continue;  // the setpoints at half the estimator's rate
    thrust.push_back({us, 0.0, 0.0, r.u(k, 0) / ts});
    torque.push_back({us, r.u(k, swap_torques ? 2 : 1) / t1, r.u(k, swap_torques ? 1 : 2) / t2, r.u(k, 3) / t3});
  }
  dir.write("log_vehicle_local_position_0.csv", csv({"timestamp", "x", "y", "z", "vx", "vy", "vz", "heading"}, pos));
  dir.write("log_vehicle_attitude_0.csv", csv({"timestamp", "q[0]", "q[1]", "q[2]", "q[3]"}, att));
  dir.write("log_vehicle_angular_velocity_0.csv", csv({"timestamp", "xyz[0]", "xyz[1]", "xyz[2]"}, rate));
  dir.write("log_vehicle_thrust_setpoint_0.csv", csv({"timestamp", "xyz[0]", "xyz[1]", "xyz[2]"}, thrust));
  dir.write("log_vehicle_torque_setpoint_0.csv", csv({"timestamp", "xyz[0]", "xyz[1]", "xyz[2]"}, torque));
}

TEST(ReplayMap, Ulog2csvDirectoryOfTheQuadrotor) {
  const std::string map_file = QSFV_SOURCE_DIR "/examples/px4-ulog2csv-quadrotor.map.json";
  const nlohmann::json mj = nlohmann::json::parse(qsfv_test::slurp(map_file));
  const verify::LogMap map = verify::parse_log_map(map_file);
  const auto sc = verify::builtin_scenario("quadrotor", "figure8");
  const verify::RunData exact = verify::run_scenario(sc, {});
  const qsfv_test::TempDir root;
  const Dir good_dir(root, "ulog-good"), bad_dir(root, "ulog-bad");
  write_quad_topics(good_dir, exact, mj, false);
  write_quad_topics(bad_dir, exact, mj, true);
  const auto good = verify::replay_log(sc, good_dir.p.string(), {}, map);
  std::printf("quadrotor as ulog2csv topics: agreement %.3g over %ld samples; %s\n", good.checks[0].value, good.samples,
              good.notes.size() > 1 ? good.notes[1].c_str() : "-");
  EXPECT_EQ(good.samples, (exact.x.rows() + 1) / 2 - 1);  // every 2nd step, the first before the position started
  EXPECT_LT(good.checks[0].value, 1e-8);
  EXPECT_TRUE(good.checks[0].pass) << good.checks[0].detail;
  ASSERT_EQ(good.notes.size(), 2u);
  EXPECT_CONTAINS(good.notes[0], "merged 5 topics");
  EXPECT_CONTAINS(good.notes[1], "dropped the first 1 samples of vehicle_torque_setpoint");
  EXPECT_NEAR(good.run.x(0, 5), exact.x(2, 5), 1e-12);  // ψ of the first kept sample (step 2)
  const auto bad = verify::replay_log(sc, bad_dir.p.string(), {}, map);
  std::printf("quadrotor, tau1 and tau2 swapped in the log: agreement %.3g (%s)\n", bad.checks[0].value, bad.checks[0].detail.c_str());
  EXPECT_FALSE(bad.checks[0].pass);
  EXPECT_GT(bad.checks[0].value, 0.5);
}

TEST(ReplayMap, BadMaps) {
  const auto sc = verify::builtin_scenario("car", "thesis-circle");
  const qsfv_test::TempDir root;
  const Dir dir(root, "bad-maps");
  const std::string log = dir.write("log.csv", "t,y1,y2,theta,phi,v,gamma_phi\n0,0,0,0,0,1,0\n");
  auto replay = [&](const verify::LogMap& m) { return input_error([&] { verify::replay_log(sc, log, {}, m); }); };
  EXPECT_CONTAINS(replay(verify::parse_log_map("heading=h")), "--columns: 'heading' is not a coordinate of the model (states: 'y1'");
  EXPECT_CONTAINS(replay(verify::parse_log_map("theta=th,x3=th")), "theta is mapped twice (as 'theta' and as 'x3')");
  EXPECT_CONTAINS(replay(verify::parse_log_map("v=speed")), "line 1: no column 'speed' for input v");
  EXPECT_CONTAINS(input_error([] { verify::parse_log_map("v"); }), "--columns: 'v' is not NAME=COLUMN");
  EXPECT_CONTAINS(input_error([] { verify::parse_log_map("v=a,v=b"); }), "--columns: 'v' is mapped twice");
  EXPECT_CONTAINS(input_error([] { verify::seconds_per("min", "--time-unit"); }), "--time-unit: time unit 'min' (known: s, ms, us, ns)");
  auto map_error = [&](const nlohmann::json& j) {
    const std::string p = dir.write("map.json", j);
    return input_error([&] { verify::parse_log_map(p); });
  };
  EXPECT_CONTAINS(map_error({{"format", "qsfv-log-map/2"}}), "field 'format': expected \"qsfv-log-map/1\"");
  EXPECT_CONTAINS(map_error({{"format", "qsfv-log-map/1"}, {"colums", {}}}), "field 'colums': unknown field");
  EXPECT_CONTAINS(map_error({{"format", "qsfv-log-map/1"}, {"time_unit", "h"}}), "field 'time_unit': time unit 'h'");
  EXPECT_CONTAINS(map_error({{"format", "qsfv-log-map/1"}, {"columns", {{"v", {{"column", "s"}, {"scale", "2"}}}}}}),
                  "field 'columns.v.scale': expected a number");
  EXPECT_CONTAINS(map_error({{"format", "qsfv-log-map/1"}, {"quaternion", {{"columns", {"a", "b", "c"}}, {"euler_zyx", {"x", "y", "z"}}}}}),
                  "field 'quaternion.columns': expected the 4 columns of (w, x, y, z), got 3");
  // Directory logs: TOPIC.FIELD, the topic's file, its instance, the time base.
  const Dir topics(root, "bad-topics");
  topics.write("log_a_0.csv", "timestamp,x\n1,2\n");
  topics.write("other_a_0.csv", "timestamp,x\n1,2\n");
  auto dir_error = [&](const std::string& text) { return input_error([&] { verify::replay_log(sc, topics.p.string(), {}, verify::parse_log_map(text)); }); };
  EXPECT_CONTAINS(dir_error("y1=a.x"), "state y2: 'y2' is not TOPIC.FIELD");
  EXPECT_CONTAINS(dir_error("y1=b.x,y2=b.x,theta=b.x,phi=b.x,v=b.x,gamma_phi=b.x"), "no CSV of topic 'b' (looked for 'b.csv', '*_b_0.csv', '*_b.csv')");
  EXPECT_CONTAINS(dir_error("y1=a.x,y2=a.x,theta=a.x,phi=a.x,v=a.x,gamma_phi=a.x"), "topic 'a' matches log_a_0.csv and other_a_0.csv");
  // Found by a hostile sweep: the time column's scale and offset act before the order check and
  // must keep time running forward; a scale that overflows a coordinate, Euler angles onto an
  // input or onto a length, a quaternion that is no rotation, a duplicated or hex cell, a time base
  // for one CSV, times beyond ±1e9 s: each is exit 2 naming it.
  EXPECT_CONTAINS(map_error({{"format", "qsfv-log-map/1"}, {"time", {{"column", "t"}, {"scale", 0}}}}),
                  "field 'time.scale': must be positive (time runs forward), got 0");
  const std::string log2 = dir.write("log2.csv", "t,y1,y2,theta,phi,v,gamma_phi\n0,0,0,0,0,10,0\n1,0,0,0,0,10,0\n");
  {
    const std::string p = dir.write("off.json", nlohmann::json{{"format", "qsfv-log-map/1"}, {"time", {{"column", "t"}, {"offset", 100}}}});
    const auto lg = verify::load_flight_log(log2, {"y1", "y2", "theta", "phi"}, {"v", "gamma_phi"}, verify::parse_log_map(p));
    EXPECT_EQ(lg.t[0], 100.0);
    EXPECT_EQ(lg.t[1], 101.0);
  }
  auto replay2 = [&](const nlohmann::json& j) {
    const std::string p = dir.write("m2.json", j);
    return input_error([&] { verify::replay_log(sc, log2, {}, verify::parse_log_map(p)); });
  };
  EXPECT_CONTAINS(replay2({{"format", "qsfv-log-map/1"}, {"columns", {{"v", {{"column", "v"}, {"scale", 1e308}}}}}}),
                  "input v = 1e+308 · 'v' + 0 overflows at sample 0 (t = 0 s)");
  EXPECT_CONTAINS(replay2({{"format", "qsfv-log-map/1"}, {"time_base", "x"}}), "time_base applies to a directory of topics, not to one CSV");
  EXPECT_CONTAINS(replay2({{"format", "qsfv-log-map/1"}, {"time", {{"column", "t"}, {"scale", 1e10}}}}),
                  "line 3: t = 1 is 1e+10 s, beyond ±1e9 s (check --time-unit)");
  const nlohmann::json q4 = {"t", "t", "t", "t"};
  EXPECT_CONTAINS(replay2({{"format", "qsfv-log-map/1"}, {"quaternion", {{"columns", q4}, {"euler_zyx", {"theta", "phi", "v"}}}}}),
                  "quaternion.euler_zyx: 'v' is not a state of the model");
  EXPECT_CONTAINS(replay2({{"format", "qsfv-log-map/1"}, {"quaternion", {{"columns", q4}, {"euler_zyx", {"y1", "theta", "phi"}}}}}),
                  "quaternion.euler_zyx: y1 is not an angle of the model (its unit is m, not rad)");
  const std::string qlog = dir.write("q.csv", "t,y1,y2,v,gamma_phi,qw,qx,qy,qz\n0,0,0,1,0,1e-320,0,0,0\n");
  EXPECT_CONTAINS(input_error([&] {
                    verify::replay_log(sc, qlog, {}, verify::parse_log_map(dir.write("q.json", nlohmann::json{
                        {"format", "qsfv-log-map/1"}, {"quaternion", {{"columns", {"qw", "qx", "qy", "qz"}}, {"euler_zyx", {"y2", "theta", "phi"}}}}})));
                  }),
                  "y2 is not an angle");
  const std::string qcar = dir.write("qc.csv", "t,y1,y2,v,gamma_phi,qw,qx,qy,qz\n0,0,0,1,0,1e-320,0,0,0\n");
  verify::LogMap qm;
  qm.quaternion = verify::QuaternionRef{{verify::ColumnRef{"", "qw"}, {"", "qx"}, {"", "qy"}, {"", "qz"}}, {"x1", "theta", "phi"}};
  EXPECT_CONTAINS(input_error([&] { verify::load_flight_log(qcar, {"x1", "y2", "theta", "phi"}, {"v", "gamma_phi"}, qm); }),
                  "sample 0 (t = 0 s): the quaternion (9.99989e-321, 0, 0, 0) has norm 0, not a rotation (a unit quaternion)");
  const std::string dup = dir.write("dup.csv", "t,y1,y2,theta,phi,v,gamma_phi,t\n0,0,0,0,0,1,0,0\n");
  EXPECT_CONTAINS(input_error([&] { verify::replay_log(sc, dup, {}); }), "line 1: column 't' (for the time) appears twice in the header");
  const std::string hex = dir.write("hex.csv", "t,y1,y2,theta,phi,v,gamma_phi\n0,0,0,0,0,0x10,0\n");
  EXPECT_CONTAINS(input_error([&] { verify::replay_log(sc, hex, {}); }), "column 6 ('v'): not a finite number: '0x10'");
  // A symbolic-link loop in a topic directory is named (not an internal error), there or as the topic.
  const Dir loops(root, "loops");
  fs::create_symlink("stray", loops.p / "stray");
  fs::create_symlink("log_a_0.csv", loops.p / "log_a_0.csv");
  EXPECT_CONTAINS(input_error([&] { verify::replay_log(sc, loops.p.string(), {}, verify::parse_log_map("y1=a.x,y2=a.x,theta=a.x,phi=a.x,v=a.x,gamma_phi=a.x")); }),
                  "is a symbolic link loop");
  // An HDF5 log carries /t in seconds and the model's order: no map applies.
  verify::LogMap us;
  us.time_unit = "us";
  const std::string h5 = dir.write("log.h5", "not read");
  EXPECT_CONTAINS(input_error([&] { verify::replay_log(sc, h5, {}, us); }), "--columns and --time-unit apply to CSV logs");
}

TEST(ReplayMap, CommandLine) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir dir;
  const auto r = qsfv_test::run_verify("--model car --scenario thesis-circle --columns v=speed", dir.p);
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.err, "--columns and --time-unit describe a log: they need --replay LOG");
  const auto both = qsfv_test::run_verify("--model car --scenario thesis-circle --replay examples/car-sign-error-log.csv --controller x.so", dir.p);
  EXPECT_EQ(both.code, 2);
  EXPECT_CONTAINS(both.err, "--controller does not apply");
  EXPECT_EQ(qsfv_test::run_verify("--model car --scenario thesis-circle --replay examples/car-sign-error-log.csv --time-unit ''", dir.p).code, 2);
  const auto ok = qsfv_test::run_verify("--model car --scenario thesis-circle --replay examples/car-sign-error-log.csv --out o", dir.p);
  EXPECT_EQ(ok.code, 1);  // the faulty controller's log fails agreement
  EXPECT_TRUE(fs::exists(dir.p / "o" / "car-replay-car-sign-error-log.h5"));
  EXPECT_CONTAINS(ok.out, "next: ");
  EXPECT_CONTAINS(ok.out, "next: " + qsfv_test::verify_exe().substr(0, qsfv_test::verify_exe().size() - 6) + "report o/car-replay-car-sign-error-log.h5 --out o/report");
}

}  // namespace
