// Campaigns (verify/campaign/campaign.hpp): deterministic in (seed, i), whatever the threads or ranks;
// a replayed run is the campaign's run; bad files exit 2 naming the field.
//   ThreadsGiveTheSameCampaign   1 and 2 OpenMP threads: identical statistics and per-run metrics
//   ReplayIsTheCampaignRun       setup_run(i) alone reproduces run i's metrics bit for bit (the
//                                campaign computes the ideal loop once; the run alone its own)
//   X0DrawsKeepTheirOwnIdealLoop with x0 drawn each run is judged against the ideal loop from its
//                                own start (sharing run 0's would change `degradation`)
//   GridRunsEveryPoint           a 3-point grid: the draws are the grid values, in order
//   StatisticsAreTheRuns'        the statistics' mean and worst case are those of the per-run metrics
//   BadDrawIsAnInputError        a relative draw that makes the mass negative names the run
//   Exe.*                        through the binary: bad files exit 2 naming the field, 2 MPI ranks
//                                (mpirun --oversubscribe) write the single-process statistics,
//                                --gains with the scenario's own poles gives the plain campaign
#include "test_util.hpp"
#include "verify/campaign/campaign.hpp"
#include "verify/campaign/ranks.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace {

namespace fs = std::filesystem;

const char* kSmall = R"({"format": "qsfv-campaign-spec/1", "name": "quad-small", "model": "quadrotor",
  "scenario": "stabilize", "runs": 6, "seed": 3,
  "fixed": {"control.rate": 50, "disturbance.gust_w20": 1},
  "vary": {"plant.mass": {"dist": "uniform", "min": -0.1, "max": 0.1, "relative": true},
           "disturbance.wind_speed": {"dist": "uniform", "min": 0, "max": 1}},
  "limits": {"degradation": 0.2}})";

verify::CampaignSpec small(const std::string& text = kSmall) {
  return verify::parse_campaign(text, "small.json", verify::campaign_variables("quadrotor"));
}

verify::CampaignResult run(const verify::CampaignSpec& spec, int threads) {
  return verify::run_campaign(spec, verify::builtin_scenario("quadrotor", spec.scenario), {}, {}, threads, {false, 5});
}

nlohmann::json without_timing(nlohmann::json j) {
  j.erase("timing");
  return j;
}

TEST(Campaign, ThreadsGiveTheSameCampaign) {
  const auto spec = small();
  const auto one = run(spec, 1), two = run(spec, 2);
  ASSERT_EQ(one.runs.size(), 6u);
  ASSERT_EQ(two.runs.size(), 6u);
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(one.runs[k].index, static_cast<long>(k));
    EXPECT_EQ(one.runs[k].metrics, two.runs[k].metrics) << "run " << k;
    EXPECT_EQ(one.runs[k].draws, two.runs[k].draws);
  }
  EXPECT_EQ(without_timing(verify::campaign_statistics(one)), without_timing(verify::campaign_statistics(two)));
  // The disturbance seeds differ per run (stream 1 of (seed, i)).
  EXPECT_NE(one.runs[0].disturbance_seed, one.runs[1].disturbance_seed);
}

TEST(Campaign, ReplayIsTheCampaignRun) {
  const auto spec = small();
  const auto res = run(spec, 2);
  const auto base = verify::builtin_scenario("quadrotor", "stabilize");
  long failing = -1;
  for (const auto& r : res.runs)
    if (!r.pass && failing < 0) failing = r.index;
  ASSERT_GE(failing, 0) << "the small campaign should have a failing run to replay";
  for (long i : {failing, (failing + 1) % 6}) {
    const verify::RunSetup s = verify::setup_run(spec, base, {}, i);
    const verify::RunData r = verify::run_scenario(s.scenario, s.options);
    const verify::CampaignRun again = verify::summarize_run(s, i, r);
    EXPECT_EQ(again.metrics, res.runs[static_cast<std::size_t>(i)].metrics) << "run " << i;
    EXPECT_EQ(again.pass, res.runs[static_cast<std::size_t>(i)].pass);
    // The run really is perturbed: plant mass = 1.6 (1 + draw), the controller's 1.6.
    ASSERT_EQ(r.plant_params.size(), 1u);
    EXPECT_NEAR(r.plant_params[0].second, 1.6 * (1 + s.draws[2].value), 1e-12);
    EXPECT_TRUE(r.disturbance.enabled);
  }
}

TEST(Campaign, X0DrawsKeepTheirOwnIdealLoop) {
  std::string text = kSmall;
  text.replace(text.find(R"("vary": {)"), 9, R"("vary": {"x0.0": {"dist": "uniform", "min": -0.5, "max": 0.5}, )");
  const auto spec = small(text);
  const auto res = run(spec, 2);
  const auto base = verify::builtin_scenario("quadrotor", "stabilize");
  for (long i : {1L, 4L}) {
    const verify::RunSetup s = verify::setup_run(spec, base, {}, i);
    const verify::CampaignRun alone = verify::summarize_run(s, i, verify::run_scenario(s.scenario, s.options));
    EXPECT_EQ(alone.metrics, res.runs[static_cast<std::size_t>(i)].metrics) << "run " << i;
  }
  // ... and that matters: run 0's ideal loop gives run 1 another departure (at t = 0, where the two
  // starts differ in x). Not for every run: run 4's worst departure, at t = 11.64 s, comes out the
  // same against both ideal loops (0.333046 both).
  const verify::RunSetup s = verify::setup_run(spec, base, {}, 1);
  verify::RunSetup shared = s;
  const verify::RunSetup s0 = verify::setup_run(spec, base, {}, 0);
  shared.options.ideal_reference = std::make_shared<const verify::RunData>(verify::run_ideal_loop(s0.scenario, s0.options));
  const double wrong = qsfv_test::check(verify::run_scenario(shared.scenario, shared.options), "degradation").value;
  const double right = qsfv_test::check(verify::run_scenario(s.scenario, s.options), "degradation").value;
  std::printf("run 1: degradation %.6g against its own ideal loop, %.6g against run 0's\n", right, wrong);
  EXPECT_GT(std::abs(wrong - right), 0.1);
}

TEST(Campaign, ShippedCampaignsParse) {
  const std::string dir = QSFV_SOURCE_DIR "/verify/campaigns/";
  const auto robust = verify::load_campaign_for(dir + "sls-figure8-robust.json", "sls");
  EXPECT_EQ(robust.runs, 200);
  EXPECT_EQ(verify::campaign_base_scenario(robust).name, "figure8");
  const auto sweep = verify::load_campaign_for(dir + "sls-figure8-rate-sweep.json", "sls");
  EXPECT_EQ(sweep.runs, 12);
  const auto d5 = verify::draw_run(sweep, 5);  // rate slowest: point 5 = (100 Hz, 1 period)
  ASSERT_EQ(d5.size(), 2u);
  EXPECT_EQ(d5[0].value, 100.0);
  EXPECT_EQ(d5[1].value, 1.0);
  EXPECT_THROW(verify::load_campaign_for(dir + "sls-figure8-robust.json", "quadrotor"), verify::InputError);
  // The designed one (issue 27): its scenario, next to it, is the drag-aware QSF with integral action.
  const auto designed = verify::load_campaign_for(dir + "sls-figure8-robust-designed.json", "sls");
  EXPECT_EQ(designed.runs, 200);
  const verify::Scenario ds = verify::campaign_base_scenario(designed);
  EXPECT_EQ(ds.params.at("rotor_drag"), 0.225);
  // … flown by gain_opt --campaign's poles: the scenario carries the shipped gains file's.
  const verify::GainsFile g = verify::load_gains_file(dir + "sls-figure8-designed.gains.json");
  EXPECT_EQ(ds.poles, g.poles);
  ASSERT_EQ(g.integral_poles.size(), 4u);
  EXPECT_EQ(ds.integral_poles, g.integral_poles);
  EXPECT_NE(ds.poles, verify::builtin_scenario("sls", "figure8").poles);  // not the thesis's
}

TEST(Campaign, OldRotorDragVariableSaysTheNewName) {
  try {
    small(R"({"format": "qsfv-campaign-spec/1", "name": "d", "model": "sls", "scenario": "stabilize", "runs": 2,
      "vary": {"disturbance.rotor_drag": {"dist": "uniform", "min": 0, "max": 0.3}}})");
    ADD_FAILURE() << "accepted";
  } catch (const verify::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("plant.rotor_drag"), std::string::npos) << e.what();
  }
}

TEST(Campaign, GridRunsEveryPoint) {
  const auto spec = small(R"({"format": "qsfv-campaign-spec/1", "name": "rates", "model": "quadrotor",
    "scenario": "stabilize", "grid": {"control.rate": [25, 50, 100]}})");
  const auto res = run(spec, 2);
  ASSERT_EQ(res.runs.size(), 3u);
  const double rates[] = {25, 50, 100};
  double prev = 1e9;
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(res.runs[k].draws.at(0).value, rates[k]);
    double deg = -1;
    for (const auto& [name, v] : res.runs[k].metrics)
      if (name == "degradation") deg = v;
    EXPECT_LT(deg, prev) << "a faster controller departs less from the continuous loop";
    prev = deg;
  }
}

TEST(Campaign, StatisticsAreTheRuns) {
  const auto res = run(small(), 2);
  const nlohmann::json st = verify::campaign_statistics(res);
  std::vector<double> deg;
  long fails = 0;
  for (const auto& r : res.runs) {
    for (const auto& [name, v] : r.metrics)
      if (name == "degradation") deg.push_back(v);
    fails += r.pass ? 0 : 1;
  }
  ASSERT_EQ(deg.size(), 6u);
  double mean = 0;
  for (double d : deg) mean += d / 6;
  const auto worst = std::max_element(deg.begin(), deg.end());
  EXPECT_NEAR(st["metrics"]["degradation"]["mean"].get<double>(), mean, 1e-15);
  EXPECT_EQ(st["metrics"]["degradation"]["max"].get<double>(), *worst);
  EXPECT_EQ(st["metrics"]["degradation"]["argmax"].get<long>(), worst - deg.begin());
  EXPECT_DOUBLE_EQ(st["failing_fraction"].get<double>(), fails / 6.0);
}

TEST(Campaign, BadDrawIsAnInputError) {
  const auto spec = small(R"({"format": "qsfv-campaign-spec/1", "name": "neg", "model": "quadrotor",
    "scenario": "stabilize", "runs": 2, "fixed": {"plant.mass": -2.0}})");
  try {
    run(spec, 1);
    ADD_FAILURE() << "a negative mass was accepted";
  } catch (const verify::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("campaign run"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("mass"), std::string::npos) << e.what();
  }
}

// --- through the binary --------------------------------------------------------------------

using qsfv_test::TempDir;

void write(const fs::path& f, const std::string& s) { std::ofstream(f) << s; }

TEST(CampaignExe, BadFilesExit2NamingTheField) {
  REQUIRE_VERIFY_EXE();
  TempDir d;
  const std::pair<std::string, std::string> cases[] = {
      {R"("vary": {"plant.mas": {"dist": "uniform", "min": 0, "max": 1}})", "vary.plant.mas"},
      {R"("vary": {"plant.mass": {"dist": "normal", "mean": 0, "std": -1}})", "vary.plant.mass.std"},
      {R"("grid": {"control.rate": []})", "grid.control.rate"},
      {R"("runs": 0)", "runs"},
  };
  for (const auto& [field, name] : cases) {
    std::string text = R"({"format": "qsfv-campaign-spec/1", "name": "bad", "model": "quadrotor", "scenario": "stabilize", )";
    text += field.find("\"runs\"") == std::string::npos ? std::string(R"("runs": 2, )") + field + "}" : field + "}";
    write(d.p / "bad.json", text);
    const auto r = qsfv_test::run_verify("--model quadrotor --campaign bad.json --out out", d.p);
    EXPECT_EQ(r.code, 2) << field << "\n" << r.err;
    EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(d.p / "out" / "bad.campaign.h5"));
  }
  const auto r = qsfv_test::run_verify("--model quadrotor --runs 5", d.p);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("need --campaign"), std::string::npos) << r.err;
}

/// The campaign with --gains: the scenario's own poles give the plain campaign's statistics (the
/// defining property: --gains replaces the poles and nothing else); other poles give other
/// statistics, in files of their own that leave the plain campaign's in place.
TEST(CampaignExe, GainsRunTheCampaignWithThosePoles) {
  REQUIRE_VERIFY_EXE();
  TempDir d;
  write(d.p / "small.json", kSmall);
  const verify::Scenario sc = verify::builtin_scenario("quadrotor", "stabilize");
  write(d.p / "own.json", nlohmann::json{{"format", "qsfv-gains/1"}, {"model", "quadrotor"}, {"poles", verify::poles_to_json(sc.poles)}}.dump());
  auto faster = sc.poles;
  for (auto& chain : faster)
    for (auto& p : chain) p *= 1.5;
  write(d.p / "fast.json", nlohmann::json{{"format", "qsfv-gains/1"}, {"model", "quadrotor"}, {"poles", verify::poles_to_json(faster)}}.dump());
  const auto plain = qsfv_test::run_verify("--model quadrotor --campaign small.json --out o --threads 1", d.p);
  const auto own = qsfv_test::run_verify("--model quadrotor --campaign small.json --gains own.json --out o --threads 1", d.p);
  const auto fast = qsfv_test::run_verify("--model quadrotor --campaign small.json --gains fast.json --out o --threads 1", d.p);
  ASSERT_TRUE(plain.code == 0 || plain.code == 1) << plain.err;
  EXPECT_EQ(own.code, plain.code) << own.err;
  ASSERT_TRUE(fast.code == 0 || fast.code == 1) << fast.err;
  std::vector<fs::path> gains_files;
  for (const auto& e : fs::directory_iterator(d.p / "o"))
    if (e.path().filename().string().starts_with("quad-small-gains-") && e.path().string().ends_with(".campaign.json"))
      gains_files.push_back(e.path());
  ASSERT_EQ(gains_files.size(), 2u) << "one statistics file per pole set beside quad-small.campaign.json";
  const auto stats_plain = nlohmann::json::parse(qsfv_test::slurp(d.p / "o" / "quad-small.campaign.json"));
  nlohmann::json stats_own, stats_fast;
  for (const auto& f : gains_files) {
    const auto j = nlohmann::json::parse(qsfv_test::slurp(f));
    (own.out.find(f.filename().string()) != std::string::npos ? stats_own : stats_fast) = j;
  }
  ASSERT_FALSE(stats_own.is_null()) << own.out;
  ASSERT_FALSE(stats_fast.is_null()) << fast.out;
  EXPECT_EQ(without_timing(stats_own), without_timing(stats_plain));
  EXPECT_NE(stats_fast["metrics"]["degradation"]["mean"], stats_plain["metrics"]["degradation"]["mean"]);
  // The printed rerun command carries the gains.
  EXPECT_NE(fast.out.find("--gains fast.json --replay"), std::string::npos) << fast.out;
  // Poles that do not fit the chains: exit 2 before any work, naming the gains file.
  write(d.p / "short.json", R"({"format": "qsfv-gains/1", "model": "quadrotor", "poles": [[-1], [-1], [-1], [-1]]})");
  const auto bad = qsfv_test::run_verify("--model quadrotor --campaign small.json --gains short.json --out o2", d.p);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("short.json: field 'poles"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(d.p / "o2"));
}

TEST(CampaignExe, TwoMpiRanksWriteTheSameStatistics) {
  REQUIRE_VERIFY_EXE();
  TempDir d;
  write(d.p / "small.json", kSmall);
  const auto one = qsfv_test::run_verify("--model quadrotor --campaign small.json --out one --threads 1", d.p);
  ASSERT_TRUE(one.code == 0 || one.code == 1) << one.err;
  const auto single = nlohmann::json::parse(qsfv_test::slurp(d.p / "one" / "quad-small.campaign.json"));
  EXPECT_EQ(single["timing"]["ranks"].get<int>(), 1);
  if (!verify::ranks::built_with_mpi()) {
    ADD_FAILURE() << "built without MPI (-DQSFV_MPI=OFF or no MPI library): the 2-rank campaign cannot run";
    return;
  }
  const std::string cmd = "cd '" + d.p.string() +
                          "' && OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 "
                          "mpirun --oversubscribe -n 2 '" + qsfv_test::verify_exe() +
                          "' --model quadrotor --campaign small.json --out two --threads 1 >mpi.out 2>mpi.err";
  const int code = qsfv_test::shell(cmd);
  EXPECT_EQ(code, one.code) << qsfv_test::slurp(d.p / "mpi.err");
  const auto two = nlohmann::json::parse(qsfv_test::slurp(d.p / "two" / "quad-small.campaign.json"));
  EXPECT_EQ(two["timing"]["ranks"].get<int>(), 2);
  EXPECT_EQ(without_timing(single), without_timing(two));
  // Runs are handed out on request: both ranks ran some, every run once.
  const auto per_rank = two["timing"]["runs_per_rank"].get<std::vector<long>>();
  ASSERT_EQ(per_rank.size(), 2u);
  EXPECT_GE(per_rank[0], 1);
  EXPECT_GE(per_rank[1], 1);
  EXPECT_EQ(per_rank[0] + per_rank[1], 6);
}

}  // namespace
