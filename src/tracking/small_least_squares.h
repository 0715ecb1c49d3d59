// Levenberg-Marquardt for a few parameters and thousands of
// residuals, fed with the normal equations J^T J and J^T r accumulated
// residual by residual: the Jacobian is never stored, and a step costs one
// pass over the residuals.
//
// It takes the steps Ceres' trust-region minimizer takes with
// LEVENBERG_MARQUARDT, DENSE_NORMAL_CHOLESKY, Jacobi scaling and bounds
// (internal/ceres/trust_region_minimizer.cc, levenberg_marquardt_strategy.cc
// and line_search.cc, 2.1): the same scaling (from the first Jacobian),
// damping, step quality, radius updates, tolerances and iteration count, and
// the projected Armijo line search Ceres runs on a bounded problem. The
// tracker solved each link with Ceres before; this keeps its figures
// (README, Speed) and drops the per-solve set-up and the stored Jacobian
// that were most of the time.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include "mimic/core/check.h"
#include "mimic/tracking/ml_estimator.h"

namespace mimic {

// A link's own solve has at most 11 parameters (rotation, translation,
// gain, bias, light), held without allocation; a chain's (EstimateChainMotion)
// has as many as its links need: MAX = Eigen::Dynamic.
constexpr int kMaxSolveParameters = 11;
template <int Max>
using SolveVectorOf = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, Max, 1>;
template <int Max>
using SolveMatrixOf = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, Max, Max>;
using SolveVector = SolveVectorOf<kMaxSolveParameters>;
using SolveMatrix = SolveMatrixOf<kMaxSolveParameters>;

// What one evaluation accumulates: the cost 1/2 sum rho(r_i^2), and (when
// asked for) J^T J and J^T r of the residuals as the loss corrects them.
template <int Max>
struct NormalEquationsOf {
  explicit NormalEquationsOf(int parameters)
      : jtj(SolveMatrixOf<Max>::Zero(parameters, parameters)),
        jtr(SolveVectorOf<Max>::Zero(parameters)) {}
  double cost = 0;
  SolveMatrixOf<Max>
      jtj;  // at least its upper triangle (Add fills that); Symmetrise() completes it
  SolveVectorOf<Max> jtr;

  // One residual R with its Jacobian row ROW (N entries), weighted by the
  // loss: rho = (rho(r^2), rho'(r^2)) (Ceres' Corrector where rho'' <= 0,
  // as for the Huber loss: residual and row scaled by sqrt(rho')).
  void Add(double r, const double* row, double rho, double rho_derivative) {
    cost += 0.5 * rho;
    const int n = int(jtr.size());
    const double s = rho_derivative == 1 ? 1 : std::sqrt(rho_derivative);
    SolveVectorOf<Max> scaled(n);
    for (int a = 0; a < n; ++a) scaled[a] = s * row[a];
    const double rs = s * r;
    for (int a = 0; a < n; ++a) {
      jtr[a] += scaled[a] * rs;
      for (int b = a; b < n; ++b) jtj(a, b) += scaled[a] * scaled[b];
    }
  }
  void Symmetrise() { jtj.template triangularView<Eigen::StrictlyLower>() = jtj.transpose(); }
};
using NormalEquations = NormalEquationsOf<kMaxSolveParameters>;

// NormalEquations::Add for N parameters known when compiling (fixed-size
// sums the compiler unrolls), added to a NormalEquations at the end.
template <int N>
struct FixedNormalEquations {
  double cost = 0;
  Eigen::Matrix<double, N, N> jtj = Eigen::Matrix<double, N, N>::Zero();
  Eigen::Matrix<double, N, 1> jtr = Eigen::Matrix<double, N, 1>::Zero();
  void Add(double r, const double* row, double rho, double rho_derivative) {
    cost += 0.5 * rho;
    const Eigen::Matrix<double, N, 1> j = Eigen::Map<const Eigen::Matrix<double, N, 1>>(row) *
                                          (rho_derivative == 1 ? 1 : std::sqrt(rho_derivative));
    const double rs = rho_derivative == 1 ? r : std::sqrt(rho_derivative) * r;
    jtj.noalias() += j * j.transpose();
    jtr += rs * j;
  }
  void AddTo(NormalEquations* equations) const {
    equations->cost += cost;
    equations->jtj += jtj;
    equations->jtr += jtr;
  }
};

// F(std::integral_constant<int, N>()) for the N of PARAMETERS (3 to
// kMaxSolveParameters): the accumulation at a size known when compiling.
template <typename F>
void WithParameterCount(int parameters, F&& f) {
  switch (parameters) {
    case 3: return f(std::integral_constant<int, 3>());
    case 4: return f(std::integral_constant<int, 4>());
    case 5: return f(std::integral_constant<int, 5>());
    case 6: return f(std::integral_constant<int, 6>());
    case 7: return f(std::integral_constant<int, 7>());
    case 8: return f(std::integral_constant<int, 8>());
    case 9: return f(std::integral_constant<int, 9>());
    case 10: return f(std::integral_constant<int, 10>());
    case 11: return f(std::integral_constant<int, 11>());
  }
  MIMIC_CHECK(false);
}

// A point of a line search: the step, the cost there and its slope along
// the search direction.
struct LineSample {
  double x = 0, value = 0, gradient = 0;
  bool value_valid = false, gradient_valid = false;
};

// Ceres' MinimizeInterpolatingPolynomial: the step in [LO, HI] where the
// polynomial through the COUNT samples' values and slopes is least (its
// critical points, the ends, the middle and the samples themselves are
// the candidates).
inline double InterpolatedMinimum(const LineSample* samples, int count, double lo, double hi) {
  if (!samples[1].value_valid) return std::clamp(0.5 * samples[1].x, lo, hi);
  int constraints = 0;
  for (int i = 0; i < count; ++i)
    constraints += int(samples[i].value_valid) + int(samples[i].gradient_valid);
  const int degree = constraints - 1;
  Eigen::MatrixXd lhs = Eigen::MatrixXd::Zero(constraints, constraints);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(constraints);
  int row = 0;
  for (int i = 0; i < count; ++i) {
    const LineSample& s = samples[i];
    if (s.value_valid) {
      for (int j = 0; j <= degree; ++j) lhs(row, j) = std::pow(s.x, degree - j);
      rhs(row++) = s.value;
    }
    if (s.gradient_valid) {
      for (int j = 0; j < degree; ++j) lhs(row, j) = (degree - j) * std::pow(s.x, degree - j - 1);
      rhs(row++) = s.gradient;
    }
  }
  Eigen::FullPivLU<Eigen::MatrixXd> lu(lhs);
  const Eigen::VectorXd polynomial = lu.setThreshold(0.0).solve(rhs);  // highest power first
  auto value_at = [&](double x) {
    double v = 0;
    for (int j = 0; j < polynomial.size(); ++j) v = v * x + polynomial[j];
    return v;
  };
  double best_x = 0.5 * (lo + hi), best = value_at(best_x);
  auto consider = [&](double x) {
    const double v = value_at(x);
    if (v < best) {
      best = v;
      best_x = x;
    }
  };
  consider(lo);
  consider(hi);
  if (polynomial.size() > 2) {
    // The derivative's roots (their real parts, as Ceres' FindPolynomialRoots).
    Eigen::VectorXd derivative(polynomial.size() - 1);
    for (int j = 0; j < derivative.size(); ++j) {
      derivative[j] = polynomial[j] * double(polynomial.size() - 1 - j);
    }
    int lead = 0;
    while (lead < derivative.size() && derivative[lead] == 0) ++lead;
    const Eigen::VectorXd d = derivative.tail(derivative.size() - lead);
    std::vector<double> roots;
    if (d.size() == 2) {
      roots.push_back(-d[1] / d[0]);
    } else if (d.size() == 3) {
      const double discriminant = d[1] * d[1] - 4 * d[0] * d[2];
      if (discriminant < 0) {
        roots.push_back(-d[1] / (2 * d[0]));
      } else {
        const double q = -0.5 * (d[1] + std::copysign(std::sqrt(discriminant), d[1]));
        roots.push_back(q / d[0]);
        if (q != 0) roots.push_back(d[2] / q);
      }
    } else if (d.size() > 3) {
      const int k = int(d.size()) - 1;
      Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(k, k);
      companion.bottomLeftCorner(k - 1, k - 1).setIdentity();
      companion.col(k - 1) = -d.tail(k).reverse() / d[0];
      const Eigen::EigenSolver<Eigen::MatrixXd> solver(companion, false);
      if (solver.info() == Eigen::Success) {
        for (int j = 0; j < k; ++j) roots.push_back(solver.eigenvalues()[j].real());
      }
    }
    for (const double root : roots) {
      if (root >= lo && root <= hi) consider(root);
    }
  }
  for (int i = 0; i < count; ++i) {
    if (samples[i].x >= lo && samples[i].x <= hi) consider(samples[i].x);
  }
  return best_x;
}

template <int Max>
struct SmallSolveOptionsOf {
  int max_iterations = 50;
  double function_tolerance = 1e-6;
  double parameter_tolerance = 1e-8;
  double gradient_tolerance = 1e-10;
  // Per parameter; infinite when unbounded.
  SolveVectorOf<Max> lower, upper;
  bool bounded = false;  // whether any bound is finite (Ceres' is_constrained)
};
using SmallSolveOptions = SmallSolveOptionsOf<kMaxSolveParameters>;

struct SmallSolveResult {
  // Ceres' num_successful_steps + num_unsuccessful_steps: iteration 0 (the
  // evaluation at the start) counts as a successful step there, and a step
  // that ends the solve on a tolerance does not count.
  int iterations = 0;
  SolverTermination termination = SolverTermination::kNoConvergence;
};

// Minimises from *X. EVALUATE(x, NormalEquationsOf<MAX>*) fills the cost
// and the normal equations at x (at least the upper triangle, Add) and
// returns false when it cannot be evaluated (a step there has infinite cost).
template <int Max, typename Evaluate>
SmallSolveResult SolveSmallLeastSquares(Evaluate&& evaluate,
                                        const SmallSolveOptionsOf<Max>& options,
                                        SolveVectorOf<Max>* x) {
  using SolveVector = SolveVectorOf<Max>;
  using SolveMatrix = SolveMatrixOf<Max>;
  using NormalEquations = NormalEquationsOf<Max>;
  constexpr double kInitialRadius = 1e4, kMaxRadius = 1e16, kMinRadius = 1e-32;
  constexpr double kMinDiagonal = 1e-6, kMaxDiagonal = 1e32;
  constexpr double kMinRelativeDecrease = 1e-3;
  constexpr int kMaxInvalidSteps = 5;
  // Ceres' line search defaults: Armijo with cubic interpolation,
  // sufficient decrease 1e-4, each step 1e-3 to 0.6 of the last, at most
  // 20, none below 1e-9.
  constexpr double kSufficientDecrease = 1e-4, kMaxContraction = 1e-3, kMinContraction = 0.6;
  constexpr int kMaxLineSearchSteps = 20;
  constexpr double kMinStepSize = 1e-9;

  const int n = int(x->size());
  auto project = [&](SolveVector v) {
    if (options.bounded) v = v.cwiseMax(options.lower).cwiseMin(options.upper);
    return v;
  };
  SmallSolveResult result;
  if (options.bounded) *x = project(*x);
  double x_norm = options.bounded ? x->norm() : -1;  // Ceres': unknown until a step succeeds
  NormalEquations at_x(n);
  if (!evaluate(*x, &at_x)) {
    result.termination = SolverTermination::kFailure;
    return result;
  }
  at_x.Symmetrise();
  SolveVector scaling(n);  // Jacobi scaling, from the first Jacobian's column norms
  for (int a = 0; a < n; ++a) scaling[a] = 1 / (1 + std::sqrt(at_x.jtj(a, a)));
  double radius = kInitialRadius, decrease_factor = 2;
  int invalid_steps = 0;
  bool last_step_successful = true;
  result.iterations = 1;
  NormalEquations candidate(n), trial(n);
  for (int iteration = 1;; ++iteration) {
    // Ceres' checks before each step.
    if (iteration > options.max_iterations) {
      result.termination = SolverTermination::kNoConvergence;
      return result;
    }
    if (last_step_successful && (*x - project(*x - at_x.jtr)).template lpNorm<Eigen::Infinity>() <=
                                    options.gradient_tolerance) {
      result.termination = SolverTermination::kConvergence;
      return result;
    }
    if (radius <= kMinRadius) {
      result.termination = SolverTermination::kConvergence;
      return result;
    }
    last_step_successful = false;
    // The damped step in scaled parameters: (J'^T J' + D / radius) d' = -J'^T r,
    // J' = J S, D the diagonal of J'^T J' (of the last accepted point).
    const SolveMatrix scaled_jtj = scaling.asDiagonal() * at_x.jtj * scaling.asDiagonal();
    const SolveVector scaled_jtr = scaling.cwiseProduct(at_x.jtr);
    SolveMatrix damped = scaled_jtj;
    for (int a = 0; a < n; ++a) {
      damped(a, a) += std::clamp(scaled_jtj(a, a), kMinDiagonal, kMaxDiagonal) / radius;
    }
    const Eigen::LLT<SolveMatrix> llt(damped);
    SolveVector scaled_step = SolveVector::Zero(n);
    bool valid = llt.info() == Eigen::Success;
    double model_cost_change = 0;
    if (valid) {
      scaled_step = -llt.solve(scaled_jtr);
      valid = scaled_step.allFinite();
    }
    if (valid) {
      // -(r . J d + |J d|^2 / 2), undamped.
      model_cost_change =
          -(scaled_step.dot(scaled_jtr) + 0.5 * scaled_step.dot(scaled_jtj * scaled_step));
      valid = model_cost_change > 0;
    }
    if (!valid) {
      if (++invalid_steps >= kMaxInvalidSteps) {
        result.termination = SolverTermination::kFailure;
        return result;
      }
      radius /= decrease_factor;
      decrease_factor *= 2;
      ++result.iterations;
      continue;
    }
    invalid_steps = 0;
    // A step the quadratic model says cannot change the cost by the
    // function tolerance would end the solve once evaluated, keeping x (as
    // Ceres does): it ends here, unevaluated. On seed_arm that saves one
    // evaluation in four, and no joint moves by more than 0.001 mm.
    if (model_cost_change <= options.function_tolerance * at_x.cost) {
      result.termination = SolverTermination::kConvergence;
      return result;
    }
    SolveVector delta = scaled_step.cwiseProduct(scaling);
    SolveVector candidate_x = project(*x + delta);
    candidate = NormalEquations(n);
    double candidate_cost =
        evaluate(candidate_x, &candidate) ? candidate.cost : std::numeric_limits<double>::max();
    if (options.bounded) {
      // Ceres' projected Armijo line search along delta, from step 1 (the
      // candidate just evaluated), each step the minimum of the polynomial
      // through the cost and slope at 0 and at the last two steps.
      const double slope = at_x.jtr.dot(delta);
      LineSample samples[3] = {{0, at_x.cost, slope, true, true},
                               {1, candidate_cost, candidate.jtr.dot(delta), false, false},
                               {}};
      samples[1].value_valid = candidate_cost < std::numeric_limits<double>::max();
      samples[1].gradient_valid = samples[1].value_valid && std::isfinite(samples[1].gradient);
      bool have_previous = false, found = true;
      for (int k = 1; !samples[1].value_valid ||
                      samples[1].value > at_x.cost + kSufficientDecrease * slope * samples[1].x;
           ++k) {
        if (k >= kMaxLineSearchSteps) {
          found = false;
          break;
        }
        const double step =
            InterpolatedMinimum(samples, have_previous ? 3 : 2, kMaxContraction * samples[1].x,
                                kMinContraction * samples[1].x);
        if (step * delta.template lpNorm<Eigen::Infinity>() < kMinStepSize) {
          found = false;
          break;
        }
        samples[2] = samples[1];
        have_previous = true;
        trial = NormalEquations(n);
        const bool evaluated = evaluate(project(*x + step * delta), &trial);
        samples[1] = {step, trial.cost, trial.jtr.dot(delta), false, false};
        samples[1].value_valid = evaluated && std::isfinite(trial.cost);
        samples[1].gradient_valid = samples[1].value_valid && std::isfinite(samples[1].gradient);
      }
      if (found && samples[1].x != 1) {
        delta *= samples[1].x;
        candidate_x = project(*x + delta);
        candidate = trial;
        candidate_cost = trial.cost;
      }
    }
    if ((*x - candidate_x).norm() <=
        options.parameter_tolerance * (x_norm + options.parameter_tolerance)) {
      result.termination = SolverTermination::kConvergence;
      return result;
    }
    if (std::fabs(at_x.cost - candidate_cost) <= options.function_tolerance * at_x.cost) {
      result.termination = SolverTermination::kConvergence;
      return result;
    }
    const double relative_decrease = candidate_cost >= std::numeric_limits<double>::max()
                                         ? std::numeric_limits<double>::lowest()
                                         : (at_x.cost - candidate_cost) / model_cost_change;
    if (relative_decrease > kMinRelativeDecrease) {
      *x = candidate_x;
      x_norm = x->norm();
      at_x = candidate;
      at_x.Symmetrise();
      radius =
          std::min(kMaxRadius,
                   radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * relative_decrease - 1.0, 3)));
      decrease_factor = 2;
      last_step_successful = true;
    } else {
      radius /= decrease_factor;
      decrease_factor *= 2;
    }
    ++result.iterations;
  }
}

}  // namespace mimic
