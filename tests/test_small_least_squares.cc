// The estimator's own Levenberg-Marquardt (tracking/small_least_squares.h)
// must take the steps Ceres takes with the options the tracker used to give
// it: the same solution, the same iteration count and termination, bounded
// or not, with Huber's loss or without.
#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "tracking/small_least_squares.h"

namespace mimic {
namespace {

// y = a exp(b x) + c sin(d x) + e: five parameters, a curved cost.
struct Sample {
  double x, y;
};
double Model(const double* p, double x) { return p[0] * std::exp(p[1] * x) + p[2] * std::sin(p[3] * x) + p[4]; }

std::vector<Sample> Samples(int outliers) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.02);
  const double truth[5] = {1.5, -0.8, 0.6, 2.3, 0.2};
  std::vector<Sample> samples;
  for (int i = 0; i < 300; ++i) {
    const double x = 4.0 * i / 300;
    samples.push_back({x, Model(truth, x) + noise(rng)});
  }
  for (int i = 0; i < outliers; ++i) samples[size_t(37 * i % 300)].y += 3;
  return samples;
}

class CurveCost : public ceres::SizedCostFunction<300, 5> {
 public:
  explicit CurveCost(const std::vector<Sample>& samples) : samples_(samples) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* p = parameters[0];
    for (size_t i = 0; i < samples_.size(); ++i) {
      double row[5];
      residuals[i] = Residual(p, samples_[i], row);
      if (jacobians && jacobians[0]) std::copy(row, row + 5, jacobians[0] + 5 * i);
    }
    return true;
  }
  static double Residual(const double* p, const Sample& s, double row[5]) {
    const double e = std::exp(p[1] * s.x);
    row[0] = e;
    row[1] = p[0] * s.x * e;
    row[2] = std::sin(p[3] * s.x);
    row[3] = p[2] * s.x * std::cos(p[3] * s.x);
    row[4] = 1;
    return Model(p, s.x) - s.y;
  }

 private:
  const std::vector<Sample>& samples_;
};

// One sample's residual, its own block: Ceres applies a loss to a block's
// squared norm, so a robust loss per sample needs a block per sample.
class SampleCost : public ceres::SizedCostFunction<1, 5> {
 public:
  explicit SampleCost(const Sample& sample) : sample_(sample) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    double row[5];
    residuals[0] = CurveCost::Residual(parameters[0], sample_, row);
    if (jacobians && jacobians[0]) std::copy(row, row + 5, jacobians[0]);
    return true;
  }

 private:
  Sample sample_;
};

struct Outcome {
  std::vector<double> x;
  int iterations;
  SolverTermination termination;
};

// As ml_estimator.cc configured Ceres for a link's solve.
Outcome WithCeres(const std::vector<Sample>& samples, std::vector<double> x, double huber,
                  const double* lower, const double* upper, int max_iterations = 50) {
  ceres::Problem problem;
  if (huber > 0) {
    for (const Sample& s : samples) {
      problem.AddResidualBlock(new SampleCost(s), new ceres::HuberLoss(huber), x.data());
    }
  } else {
    problem.AddResidualBlock(new CurveCost(samples), nullptr, x.data());
  }
  for (int i = 0; i < 5; ++i) {
    if (lower && std::isfinite(lower[i])) problem.SetParameterLowerBound(x.data(), i, lower[i]);
    if (upper && std::isfinite(upper[i])) problem.SetParameterUpperBound(x.data(), i, upper[i]);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  options.max_num_iterations = max_iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  options.function_tolerance = 1e-6;
  options.parameter_tolerance = 1e-10;
  options.gradient_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const SolverTermination termination = summary.termination_type == ceres::CONVERGENCE
                                            ? SolverTermination::kConvergence
                                        : summary.termination_type == ceres::NO_CONVERGENCE
                                            ? SolverTermination::kNoConvergence
                                            : SolverTermination::kFailure;
  return {x, summary.num_successful_steps + summary.num_unsuccessful_steps, termination};
}

Outcome Ours(const std::vector<Sample>& samples, const std::vector<double>& start, double huber,
             const double* lower, const double* upper, int max_iterations = 50) {
  SmallSolveOptions options;
  options.max_iterations = max_iterations;
  options.function_tolerance = 1e-6;
  options.parameter_tolerance = 1e-10;
  options.gradient_tolerance = 1e-14;
  options.lower = SolveVector::Constant(5, -std::numeric_limits<double>::infinity());
  options.upper = SolveVector::Constant(5, std::numeric_limits<double>::infinity());
  for (int i = 0; i < 5; ++i) {
    if (lower) options.lower[i] = lower[i];
    if (upper) options.upper[i] = upper[i];
  }
  options.bounded = lower || upper;
  SolveVector x = Eigen::Map<const Eigen::VectorXd>(start.data(), 5);
  auto evaluate = [&](const SolveVector& at, NormalEquations* equations) {
    for (const Sample& s : samples) {
      double row[5];
      const double r = CurveCost::Residual(at.data(), s, row);
      const double s2 = r * r;
      if (huber > 0 && s2 > huber * huber) {
        equations->Add(r, row, 2 * huber * std::sqrt(s2) - huber * huber, huber / std::sqrt(s2));
      } else {
        equations->Add(r, row, s2, 1);
      }
    }
    return std::isfinite(equations->cost);
  };
  const SmallSolveResult result = SolveSmallLeastSquares(evaluate, options, &x);
  return {std::vector<double>(x.data(), x.data() + 5), result.iterations, result.termination};
}

void ExpectSame(const Outcome& ceres, const Outcome& ours) {
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(ours.x[size_t(i)], ceres.x[size_t(i)], 1e-9) << i;
  EXPECT_EQ(ours.iterations, ceres.iterations);
  EXPECT_EQ(ours.termination, ceres.termination);
}

TEST(SmallLeastSquares, TakesCeresStepsFromAFarStart) {
  const std::vector<Sample> samples = Samples(0);
  for (const std::vector<double>& start : {std::vector<double>{1, -1, 1, 2, 0},
                                           std::vector<double>{0.5, 0, 0.1, 2.6, 1},
                                           std::vector<double>{3, -2, -0.5, 1.8, -1}}) {
    const Outcome ceres = WithCeres(samples, start, 0, nullptr, nullptr);
    ASSERT_GT(ceres.iterations, 3);  // a real solve, not one step
    ExpectSame(ceres, Ours(samples, start, 0, nullptr, nullptr));
  }
}

TEST(SmallLeastSquares, TakesCeresStepsWithBoundsThatHold) {
  // The offset's optimum (0.2) is below its bound: both end on the bound,
  // through Ceres' projected line search.
  const std::vector<Sample> samples = Samples(0);
  const double inf = std::numeric_limits<double>::infinity();
  const double lower[5] = {-inf, -inf, -inf, -inf, 0.5};
  const double upper[5] = {2.0, inf, inf, inf, inf};
  const std::vector<double> start{1, -1, 1, 2, 1};
  const Outcome ceres = WithCeres(samples, start, 0, lower, upper);
  EXPECT_NEAR(ceres.x[4], 0.5, 1e-12);
  ExpectSame(ceres, Ours(samples, start, 0, lower, upper));
}

TEST(SmallLeastSquares, TakesCeresStepsWithHubersLoss) {
  const std::vector<Sample> samples = Samples(20);
  const std::vector<double> start{1, -1, 1, 2, 0};
  const Outcome ceres = WithCeres(samples, start, 0.1, nullptr, nullptr);
  const Outcome plain = WithCeres(samples, start, 0, nullptr, nullptr);
  EXPECT_GT(std::fabs(ceres.x[4] - plain.x[4]), 1e-3);  // the loss changes the solution
  ExpectSame(ceres, Ours(samples, start, 0.1, nullptr, nullptr));
}

TEST(SmallLeastSquares, StopsAtTheIterationLimitAsCeresDoes) {
  const std::vector<Sample> samples = Samples(0);
  const std::vector<double> start{3, -2, -0.5, 1.8, -1};
  const Outcome ceres = WithCeres(samples, start, 0, nullptr, nullptr);
  ASSERT_GT(ceres.iterations, 3);
  for (const int limit : {1, 2, 3}) {
    const Outcome limited = WithCeres(samples, start, 0, nullptr, nullptr, limit);
    EXPECT_EQ(limited.termination, SolverTermination::kNoConvergence);
    ExpectSame(limited, Ours(samples, start, 0, nullptr, nullptr, limit));
  }
}

TEST(SmallLeastSquares, FixedSizeSumsEqualTheGeneralOnes) {
  std::mt19937 rng(3);
  std::normal_distribution<double> value(0, 1);
  NormalEquations general(7), fixed_sum(7);
  FixedNormalEquations<7> fixed;
  for (int i = 0; i < 50; ++i) {
    double row[7];
    for (double& v : row) v = value(rng);
    const double r = value(rng), rho_derivative = i % 3 == 0 ? 0.25 : 1;
    general.Add(r, row, r * r * rho_derivative, rho_derivative);
    fixed.Add(r, row, r * r * rho_derivative, rho_derivative);
  }
  fixed.AddTo(&fixed_sum);
  general.Symmetrise();
  fixed_sum.Symmetrise();
  EXPECT_NEAR(fixed_sum.cost, general.cost, 1e-12);
  EXPECT_LT((fixed_sum.jtj - general.jtj).norm(), 1e-12);
  EXPECT_LT((fixed_sum.jtr - general.jtr).norm(), 1e-12);
}

}  // namespace
}  // namespace mimic
