// Robust gains (gain_opt --campaign): the plants are the campaign's runs and the objective is
// the worst of them.
//   CampaignPlantsAreTheCampaignRuns  plant "run i" is verify's campaign run i (its ISE and t_end
//                                     equal those of setup_run(i) run alone)
//   ObjectiveIsTheWorstRun            the campaign problem's objective at the defaults equals the
//                                     maximum over one-run problems (each nominal + run i), and
//                                     exceeds the nominal-only objective
//   RunsTakesTheFirstRuns             --runs N: plants 0 … N−1 of the full campaign, configuration for
//                                     configuration; --runs without --campaign: exit 2
//   BadCombinations                   --campaign with --scenario, or for another model: exit 2
//   VerdictIsTheCampaignsVerdict      with --campaign the third constraint is "<scenario>.verdict" =
//                                     ln(severity) of the worst allowed run, ≤ 0 exactly when verify's
//                                     campaign passes the run; planted: a limit of 0.1 mm on
//                                     tracking_final makes it ln(tracking_final / 1e-4) > 0
//   IntegralRunsAreVerifysIntegralRuns --integral: plant "run i" with a candidate is verify's run i
//                                     with --gains of the candidate and integral poles tied to each
//                                     chain's slowest pole (and differs from the run without)
#include "gain_opt/driver.hpp"
#include "gain_opt/objective.hpp"
#include "qsf/gains.hpp"
#include "verify/campaign/campaign.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

namespace {

namespace fs = std::filesystem;

const char* kCampaign = R"({"format": "qsfv-campaign-spec/1", "name": "quad-robust", "model": "quadrotor",
  "scenario": "stabilize", "runs": 3, "seed": 2, "actuator": "px4",
  "fixed": {"control.rate": 50, "control.delay": 1, "disturbance.gust_w20": 1},
  "vary": {"plant.mass": {"dist": "uniform", "min": -0.2, "max": 0.2, "relative": true},
           "disturbance.wind_speed": {"dist": "uniform", "min": 0, "max": 2}}})";

std::string campaign_file() {
  const fs::path p = fs::temp_directory_path() / ("qsfv-robust-" + std::to_string(::getpid()) + ".json");
  std::ofstream(p) << kCampaign;
  return p.string();
}

TEST(RobustGains, CampaignPlantsAreTheCampaignRuns) {
  verify::Scenario base;
  const auto plants = gain_opt::campaign_plants(campaign_file(), "quadrotor", base);
  ASSERT_EQ(plants.size(), 3u);
  gain_opt::GainProblem P({base}, gain_opt::ObjectiveSpec{}, plants);
  ASSERT_EQ(P.plants().size(), 4u);  // nominal + 3 runs
  const auto m = P.run_all(std::nullopt);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& s = *plants[i].campaign_run;
    const auto alone = gain_opt::compute_metrics(verify::run_scenario(s.scenario, s.options), P.spec());
    EXPECT_EQ(m[0][i + 1].ise, alone.ise) << "run " << i;
    EXPECT_EQ(m[0][i + 1].t_end, alone.t_end);
    EXPECT_NE(m[0][i + 1].ise, m[0][0].ise) << "run " << i << " is perturbed";
  }
}

TEST(RobustGains, IntegralRunsAreVerifysIntegralRuns) {
  verify::Scenario base;
  const auto plants = gain_opt::campaign_plants(campaign_file(), "quadrotor", base);
  gain_opt::GainProblem P({base}, gain_opt::ObjectiveSpec{}, plants);
  P.set_integral(true);
  const gain_opt::Poles cand = {{-1.2, -1.2, -1.4, -1.4}, {-1.3, -1.3, -1.3, -1.3}, {-1.5, -1.5}, {-2.0, -2.5}};
  EXPECT_EQ(qsf::slowest_poles(cand), (std::vector<double>{-1.2, -1.3, -1.5, -2.0}));
  const auto m = P.run_all(cand);
  const auto& s = *plants[1].campaign_run;
  verify::RunOptions opt = s.options;
  opt.poles = cand;
  opt.integral_poles = std::vector<double>{-1.2, -1.3, -1.5, -2.0};
  const verify::RunData with = verify::run_scenario(s.scenario, opt);
  EXPECT_EQ(with.integral_poles.size(), 4u);
  EXPECT_EQ(m[0][2].ise, gain_opt::compute_metrics(with, P.spec()).ise);
  opt.integral_poles.reset();
  EXPECT_NE(m[0][2].ise, gain_opt::compute_metrics(verify::run_scenario(s.scenario, opt), P.spec()).ise);
}

std::string campaign_file_with(const std::string& limits) {
  std::string text = kCampaign;
  text.insert(text.rfind('}'), ", \"limits\": " + limits);
  const fs::path p = fs::temp_directory_path() / ("qsfv-robust-lim-" + std::to_string(::getpid()) + ".json");
  std::ofstream(p) << text;
  return p.string();
}

TEST(RobustGains, VerdictIsTheCampaignsVerdict) {
  for (const std::string& limits : {std::string("{}"), std::string(R"({"tracking_final": 1e-4})")}) {
    const std::string file = campaign_file_with(limits);
    verify::Scenario base;
    const auto plants = gain_opt::campaign_plants(file, "quadrotor", base);
    const verify::CampaignSpec spec = verify::load_campaign_for(file, "quadrotor");
    for (std::size_t i = 0; i < plants.size(); ++i) {
      gain_opt::GainProblem one({base}, gain_opt::ObjectiveSpec{}, {plants[i]});
      ASSERT_TRUE(one.campaign());
      ASSERT_EQ(one.constraint_names()[2], base.name + ".verdict");
      const auto m = one.run_all(std::nullopt);
      const gain_opt::Evaluation e = one.assess(m);
      const auto& s = *plants[i].campaign_run;
      const verify::CampaignRun c = verify::summarize_run(s, static_cast<long>(i), verify::run_scenario(s.scenario, s.options));
      // The nominal plant (not a campaign run) is not judged: the constraint is run i's alone.
      EXPECT_DOUBLE_EQ(e.constraints[2], std::max(-1.0, std::log(std::clamp(c.severity, 1e-6, 1e6)))) << limits << " run " << i;
      EXPECT_EQ(e.constraints[2] <= 0, c.pass) << limits << " run " << i;
      if (limits != "{}") {
        double tracking = -1;
        for (const auto& [k, v] : c.metrics)
          if (k == "tracking_final") tracking = v;
        EXPECT_FALSE(c.pass);
        EXPECT_NEAR(e.constraints[2], std::log(tracking / 1e-4), 1e-9) << "run " << i;
      }
    }
  }
}

TEST(RobustGains, ObjectiveIsTheWorstRun) {
  verify::Scenario base;
  const auto plants = gain_opt::campaign_plants(campaign_file(), "quadrotor", base);
  gain_opt::GainProblem all({base}, gain_opt::ObjectiveSpec{}, plants);
  const double J = all.assess(all.calibrate()).objective;
  double worst = 0;
  for (const auto& p : plants) {
    gain_opt::GainProblem one({base}, gain_opt::ObjectiveSpec{}, {p});
    worst = std::max(worst, one.assess(one.calibrate()).objective);
  }
  gain_opt::GainProblem nominal({base}, gain_opt::ObjectiveSpec{}, {});
  const double Jn = nominal.assess(nominal.calibrate()).objective;
  std::printf("robust objective at the defaults %.6g (nominal only %.6g)\n", J, Jn);
  EXPECT_EQ(J, worst);
  EXPECT_GT(J, 1.5 * Jn);
}

/// --runs N: the campaign's first N runs, the very plants of the full campaign's runs 0 … N−1.
TEST(RobustGains, RunsTakesTheFirstRuns) {
  verify::Scenario base_all, base_two;
  const auto all = gain_opt::campaign_plants(campaign_file(), "quadrotor", base_all);
  const auto two = gain_opt::campaign_plants(campaign_file(), "quadrotor", base_two, 2);
  ASSERT_EQ(all.size(), 3u);
  ASSERT_EQ(two.size(), 2u);
  for (std::size_t i = 0; i < two.size(); ++i) {
    EXPECT_EQ(two[i].label, all[i].label);
    EXPECT_EQ(two[i].campaign_run->options.params, all[i].campaign_run->options.params);
    EXPECT_EQ(two[i].campaign_run->options.plant_params.size(), all[i].campaign_run->options.plant_params.size());
    EXPECT_EQ(verify::config_hash(two[i].campaign_run->scenario, two[i].campaign_run->options),
              verify::config_hash(all[i].campaign_run->scenario, all[i].campaign_run->options))
        << "run " << i;
  }
  // --runs without --campaign, and more runs than a grid has: exit 2 (InputError).
  gain_opt::Config cfg;
  cfg.model = "quadrotor";
  cfg.campaign_runs = 2;
  cfg.out_dir = (fs::temp_directory_path() / "qsfv-robust-out-runs").string();
  try {
    gain_opt::run(cfg);
    ADD_FAILURE() << "--runs without --campaign was accepted";
  } catch (const verify::InputError& e) {
    EXPECT_STREQ(e.what(), "--runs needs --campaign FILE");
  }
  EXPECT_FALSE(fs::exists(cfg.out_dir));
}

TEST(RobustGains, BadCombinations) {
  gain_opt::Config cfg;
  cfg.model = "quadrotor";
  cfg.campaign_file = campaign_file();
  cfg.scenarios = {"stabilize"};
  cfg.out_dir = (fs::temp_directory_path() / "qsfv-robust-out").string();
  EXPECT_THROW(gain_opt::run(cfg), verify::InputError);
  verify::Scenario base;
  try {
    gain_opt::campaign_plants(campaign_file(), "sls", base);
    ADD_FAILURE() << "a quadrotor campaign was accepted for the SLS";
  } catch (const verify::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the campaign is for 'quadrotor', not 'sls'"), std::string::npos) << e.what();
  }
}

}  // namespace

namespace {

// The percentile objective and the allowed failing fraction are order statistics over the plants:
// with 4 plants, percentile 50 is the 2nd smallest objective, max_failing 0.25 keeps the 3rd
// smallest value of each constraint; planted beside it: the defaults (100, 0) are the maximum.
TEST(RobustGains, PercentileAndFailingFractionAreOrderStatistics) {
  verify::Scenario base;
  const auto plants = gain_opt::campaign_plants(campaign_file(), "quadrotor", base);
  gain_opt::ObjectiveSpec worst, median;
  median.percentile = 50;
  median.max_failing = 0.25;
  gain_opt::GainProblem W({base}, worst, plants), M({base}, median, plants);
  const auto mw = W.calibrate();
  (void)M.calibrate();
  const gain_opt::Evaluation ew = W.assess(mw), em = M.assess(mw);
  std::vector<double> J;
  for (std::size_t p = 0; p < 4; ++p) {
    gain_opt::GainProblem one({base}, worst, {});
    std::vector<std::vector<gain_opt::RunMetrics>> single{{mw[0][p]}};
    (void)one.calibrate();
    J.push_back(one.assess(single).objective);
  }
  std::sort(J.begin(), J.end());
  std::printf("plant objectives %.4g %.4g %.4g %.4g: worst %.4g, median %.4g\n", J[0], J[1], J[2], J[3], ew.objective,
              em.objective);
  EXPECT_EQ(ew.objective, J[3]);
  EXPECT_EQ(em.objective, J[1]);
  EXPECT_LT(em.objective, ew.objective);
  for (std::size_t k = 0; k < ew.constraints.size(); ++k) EXPECT_LE(em.constraints[k], ew.constraints[k]);
}

}  // namespace
