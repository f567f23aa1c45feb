// Stepsize rules (Eq 25, 1/n, constant, BAKF) and the exploration rate η = κ/n'.
#include <gtest/gtest.h>

#include "common/error.h"
#include "trainer/learning/learner.h"

namespace hhadp {
namespace {

TEST(Stepsize, HarmonicIsEq25) {
  LearnerOptions o;  // a = 5
  EXPECT_DOUBLE_EQ(Stepsize(o, 1, nullptr, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Stepsize(o, 2, nullptr, 0.0), 5.0 / 6.0);
  EXPECT_DOUBLE_EQ(Stepsize(o, 6, nullptr, 0.0), 0.5);
  o.harmonic_a = 1.0;
  EXPECT_DOUBLE_EQ(Stepsize(o, 4, nullptr, 0.0), 0.25);
}

TEST(Stepsize, OneOverNAndConstant) {
  LearnerOptions o;
  o.stepsize = StepsizeRule::kOneOverN;
  EXPECT_DOUBLE_EQ(Stepsize(o, 1, nullptr, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Stepsize(o, 8, nullptr, 0.0), 0.125);
  o.stepsize = StepsizeRule::kConstant;
  o.constant_alpha = 0.3;
  EXPECT_DOUBLE_EQ(Stepsize(o, 1, nullptr, 0.0), 1.0);  // first observation replaces V̄^0
  EXPECT_DOUBLE_EQ(Stepsize(o, 9, nullptr, 0.0), 0.3);
}

TEST(Stepsize, BakfFallsOnNoiseAndRisesOnABias) {
  LearnerOptions o;
  o.stepsize = StepsizeRule::kBakf;
  BakfState b;
  double v = 0.0;
  double alpha = 0.0;
  // Stationary noisy observations around 10: α falls well below 1 but stays >= 1/n.
  for (std::uint32_t n = 1; n <= 200; ++n) {
    const double obs = 10.0 + ((n % 2) ? 1.0 : -1.0);
    alpha = Stepsize(o, n, &b, v - obs);
    EXPECT_GE(alpha, 1.0 / n - 1e-15);
    EXPECT_LE(alpha, 1.0);
    v = (1 - alpha) * v + alpha * obs;
  }
  EXPECT_LT(alpha, 0.2);
  EXPECT_NEAR(v, 10.0, 1.0);
  // The mean jumps to 100: the bias term drives α up again.
  double alpha_after = 0.0;
  for (std::uint32_t n = 201; n <= 220; ++n) {
    alpha_after = Stepsize(o, n, &b, v - 100.0);
    v = (1 - alpha_after) * v + alpha_after * 100.0;
  }
  EXPECT_GT(alpha_after, 2 * alpha);
  EXPECT_NEAR(v, 100.0, 10.0);
}

TEST(Exploration, VisitDecayEpsilonAndNone) {
  LearnerOptions o;                              // κ = 0.2
  EXPECT_DOUBLE_EQ(ExplorationRate(o, 0), 0.2);  // n' >= 1
  EXPECT_DOUBLE_EQ(ExplorationRate(o, 1), 0.2);
  EXPECT_DOUBLE_EQ(ExplorationRate(o, 4), 0.05);
  o.exploration = ExplorationRule::kEpsilonGreedy;
  o.epsilon = 0.07;
  EXPECT_DOUBLE_EQ(ExplorationRate(o, 1000), 0.07);
  o.exploration = ExplorationRule::kNone;
  EXPECT_DOUBLE_EQ(ExplorationRate(o, 1), 0.0);
}

TEST(LearnerOptions, ValidateNamesTheField) {
  LearnerOptions o;
  o.kappa = 2.0;
  try {
    o.Validate();
    FAIL() << "kappa = 2 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("kappa"), std::string::npos);
  }
}

}  // namespace
}  // namespace hhadp
