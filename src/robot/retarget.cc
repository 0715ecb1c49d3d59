// Retargeting: the joint angles of a robot arm that point its upper arm and
// forearm as the tracked person's point. The residual is in
// include/mimic/robot/retarget.h.
#include "mimic/robot/retarget.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "core/text_format.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Rotates `v` by `angle` about the unit `axis` (Rodrigues' formula, exact at
// every angle, so Jets see the true derivative at 0 too).
template <typename T>
Vector3<T> RotateAbout(const Eigen::Vector3d& axis, const T& angle, const Vector3<T>& v) {
  using std::cos;
  using std::sin;
  const Vector3<T> a = axis.cast<T>();
  const T c = cos(angle);
  return v * c + a.cross(v) * sin(angle) + a * (a.dot(v) * (T(1) - c));
}

// The fixed origin of one joint on the way from the arm's base to a link,
// then its rotation by parameter `index` (-1: a fixed joint, or a joint
// outside the arm held at `angle`).
struct ChainStep {
  Rigid3d parent_from_joint;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  int index = -1;
  double angle = 0;
};
using Chain = std::vector<ChainStep>;

// The origin of the chain's last link in the base link,
// t_1 + R_1 A_1 (t_2 + R_2 A_2 (... t_n)), from the inside out: matrix-vector
// products only, which keeps the Jacobian cheap.
template <typename T>
Vector3<T> ChainOrigin(const Chain& chain, const T* q) {
  Vector3<T> v = Vector3<T>::Zero();
  for (size_t k = chain.size(); k-- > 0;) {
    const ChainStep& step = chain[k];
    if (k + 1 < chain.size()) {  // the last joint's own rotation does not move its origin
      if (step.index >= 0) {
        v = RotateAbout(step.axis, q[step.index], v);
      } else if (step.angle != 0) {
        v = RotateAbout(step.axis, T(step.angle), v);
      }
    }
    v = step.parent_from_joint.rotation.cast<T>() * v +
        step.parent_from_joint.translation.cast<T>();
  }
  return v;
}

struct ArmChains {
  Chain shoulder, elbow, wrist;
};

template <typename T>
Vector3<T> Unit(const Vector3<T>& v) {
  using std::sqrt;
  return v / sqrt(v.squaredNorm());
}

// Residuals: robot minus person unit directions of the upper arm and the
// forearm, then continuity_weight * (q - previous).
struct RetargetCost {
  const ArmChains* chains;
  Eigen::Vector3d upper_arm, forearm;  // unit, base link
  std::vector<double> previous;
  double weight;

  // One parameter block per joint, so that Solve can hold one constant.
  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const {
    std::vector<T> angles(previous.size());
    for (size_t i = 0; i < angles.size(); ++i) angles[i] = parameters[i][0];
    const T* q = angles.data();
    const Vector3<T> s = ChainOrigin(chains->shoulder, q);
    const Vector3<T> e = ChainOrigin(chains->elbow, q);
    const Vector3<T> w = ChainOrigin(chains->wrist, q);
    const Vector3<T> u = Unit<T>(e - s), f = Unit<T>(w - e);
    for (int i = 0; i < 3; ++i) {
      residuals[i] = u[i] - upper_arm[i];
      residuals[3 + i] = f[i] - forearm[i];
    }
    for (size_t i = 0; i < previous.size(); ++i) {
      residuals[6 + i] = weight * (q[i] - previous[i]);
    }
    return true;
  }

  double Cost(const std::vector<double>& q) const {
    const Eigen::Vector3d s = ChainOrigin(chains->shoulder, q.data());
    const Eigen::Vector3d e = ChainOrigin(chains->elbow, q.data());
    const Eigen::Vector3d w = ChainOrigin(chains->wrist, q.data());
    double cost = ((e - s).normalized() - upper_arm).squaredNorm() +
                  ((w - e).normalized() - forearm).squaredNorm();
    for (size_t i = 0; i < q.size(); ++i) cost += std::pow(weight * (q[i] - previous[i]), 2);
    return cost;
  }
};

double Angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// The joints from `base` down to `link`, outermost last.
Chain ChainTo(const Robot& robot, const std::string& base, const std::string& link,
              const std::vector<std::string>& arm_joints, const Posture& previous) {
  Chain chain;
  std::string at = link;
  while (at != base) {
    const auto joint = std::find_if(robot.joints.begin(), robot.joints.end(),
                                    [&](const RobotJoint& j) { return j.child_link == at; });
    if (joint == robot.joints.end()) {
      throw Error("robot '" + robot.name + "': arm link '" + link +
                  "' is not below the arm's base link '" + base + "'");
    }
    ChainStep step;
    step.parent_from_joint = joint->parent_from_joint;
    if (joint->revolute) {
      step.axis = joint->axis;
      const auto in_arm = std::find(arm_joints.begin(), arm_joints.end(), joint->name);
      if (in_arm != arm_joints.end()) {
        step.index = static_cast<int>(in_arm - arm_joints.begin());
      } else if (const auto it = previous.find(joint->name);
                 it != previous.end() && std::isfinite(it->second)) {
        step.angle = it->second;
      }
    }
    chain.push_back(step);
    at = joint->parent_link;
  }
  std::reverse(chain.begin(), chain.end());
  return chain;
}

struct Solution {
  std::vector<double> q;
  double cost = kInf;
  bool converged = false;
};

// Bounded least squares from `start`. Ceres projects its steps onto the
// bounds, which can stall a few hundredths of cost short of the minimum when
// a joint presses against its limit; so joints at a limit with the gradient
// pushing outwards are then held there and the rest solved again (an active
// set, at most three rounds).
Solution Solve(const RetargetCost& cost, const std::vector<double>& start,
               const std::vector<double>& lower, const std::vector<double>& upper,
               int max_iterations) {
  Solution out;
  out.q = start;
  const int n = static_cast<int>(start.size());
  auto* function = new ceres::DynamicAutoDiffCostFunction<RetargetCost, 8>(new RetargetCost(cost));
  std::vector<double*> blocks;
  for (int i = 0; i < n; ++i) {
    function->AddParameterBlock(1);
    blocks.push_back(&out.q[i]);
  }
  function->SetNumResiduals(6 + n);
  ceres::Problem problem;
  problem.AddResidualBlock(function, nullptr, blocks);
  for (int i = 0; i < n; ++i) {
    if (std::isfinite(lower[i])) problem.SetParameterLowerBound(blocks[i], 0, lower[i]);
    if (std::isfinite(upper[i])) problem.SetParameterUpperBound(blocks[i], 0, upper[i]);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = std::max(1, max_iterations);
  // Steps below 1e-8 rad, relative cost decrease below 1e-10: far below
  // what a robot joint resolves; tighter only creeps at singular postures.
  options.function_tolerance = 1e-10;
  options.gradient_tolerance = 1e-10;
  options.parameter_tolerance = 1e-8;
  options.logging_type = ceres::SILENT;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  std::vector<bool> held(n, false);
  for (int round = 0; round < 3 && summary.IsSolutionUsable(); ++round) {
    ceres::Problem::EvaluateOptions evaluate;
    evaluate.parameter_blocks = blocks;
    std::vector<double> gradient;
    problem.Evaluate(evaluate, nullptr, nullptr, &gradient, nullptr);
    bool more = false;
    for (int i = 0; i < n; ++i) {
      const bool push_down = out.q[i] <= lower[i] + 1e-12 && gradient[i] > 0;
      const bool push_up = out.q[i] >= upper[i] - 1e-12 && gradient[i] < 0;
      if (!held[i] && (push_down || push_up)) {
        problem.SetParameterBlockConstant(blocks[i]);
        held[i] = more = true;
      }
    }
    if (!more || std::all_of(held.begin(), held.end(), [](bool h) { return h; })) break;
    ceres::Solve(options, &problem, &summary);
  }
  bool finite = true;
  for (int i = 0; i < n; ++i) {
    finite = finite && std::isfinite(out.q[i]);
    out.q[i] = std::clamp(out.q[i], lower[i], upper[i]);  // Ceres keeps them; rounding aside
  }
  if (!summary.IsSolutionUsable() || !finite) {
    out.q = start;
    return out;
  }
  out.cost = cost.Cost(out.q);
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  return out;
}

// The `count` lowest-cost postures of a coarse grid, with their costs,
// lowest first. The grid spans the joints that move the elbow or wrist
// (found by trying them at a few postures: a joint may move nothing at one,
// as a shoulder yaw with the elbow straight); the others stay at `start`.
// About 1000 evaluations.
std::vector<std::pair<double, std::vector<double>>> GridSeeds(
    const RetargetCost& cost, const ArmChains& chains, const std::vector<double>& start,
    const std::vector<double>& lower, const std::vector<double>& upper, size_t count) {
  const int n = static_cast<int>(start.size());
  const auto range = [&](int i) {
    return std::make_pair(std::isfinite(lower[i]) ? lower[i] : -M_PI,
                          std::isfinite(upper[i]) ? upper[i] : M_PI);
  };
  std::vector<std::vector<double>> probes = {start, start, start};
  for (int i = 0; i < n; ++i) {
    const auto [lo, hi] = range(i);
    probes[1][i] = lo + 0.5 * (hi - lo);
    probes[2][i] = lo + 0.3 * (hi - lo);
  }
  std::vector<int> moving;
  for (int i = 0; i < n; ++i) {
    bool moves = false;
    for (const std::vector<double>& probe : probes) {
      std::vector<double> q = probe;
      q[i] += 0.3;
      moves =
          moves ||
          (ChainOrigin(chains.elbow, q.data()) - ChainOrigin(chains.elbow, probe.data())).norm() +
                  (ChainOrigin(chains.wrist, q.data()) - ChainOrigin(chains.wrist, probe.data()))
                      .norm() >
              1e-9;
    }
    if (moves) moving.push_back(i);
  }
  const int m = static_cast<int>(moving.size());
  if (m == 0) return {};
  const int steps = std::clamp(static_cast<int>(std::pow(1000.0, 1.0 / m)), 2, 5);
  std::vector<std::pair<double, std::vector<double>>> grid;
  std::vector<int> k(m, 0);
  for (bool more = true; more;) {
    std::vector<double> q = start;
    for (int a = 0; a < m; ++a) {
      const auto [lo, hi] = range(moving[a]);
      q[moving[a]] = lo + (k[a] + 0.5) / steps * (hi - lo);
    }
    grid.emplace_back(cost.Cost(q), q);
    more = false;
    for (int a = 0; a < m && !more; ++a) {
      more = ++k[a] < steps;
      if (!more) k[a] = 0;
    }
  }
  // Lowest first, but apart: neighbours of a chosen point mostly fall into
  // its basin, so a seed must differ from every chosen one by two grid steps
  // in some joint.
  std::sort(grid.begin(), grid.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::pair<double, std::vector<double>>> seeds;
  for (const auto& candidate : grid) {
    if (seeds.size() >= count) break;
    const bool apart = std::all_of(seeds.begin(), seeds.end(), [&](const auto& chosen) {
      for (const int i : moving) {
        const auto [lo, hi] = range(i);
        if (std::abs(candidate.second[i] - chosen.second[i]) > 1.5 * (hi - lo) / steps) {
          return true;
        }
      }
      return false;
    });
    if (apart) seeds.push_back(candidate);
  }
  return seeds;
}

}  // namespace

bool RetargetOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!robot_from_camera.allFinite() ||
      !(robot_from_camera * robot_from_camera.transpose()).isIdentity(1e-6)) {
    problem = "robot_from_camera must be a rotation";
  } else if (!(continuity_weight >= 0 && std::isfinite(continuity_weight))) {
    problem = "continuity_weight must be >= 0, got " + FormatNumber(continuity_weight);
  } else if (max_iterations < 1) {
    problem = "max_iterations must be at least 1, got " + std::to_string(max_iterations);
  }
  if (why) *why = problem;
  return problem.empty();
}

RetargetResult RetargetArm(const Robot& robot, const RobotArm& arm,
                           const Eigen::Vector3d& upper_arm_in_cam,
                           const Eigen::Vector3d& forearm_in_cam, const Posture& previous,
                           const RetargetOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error("retarget options: " + why);
  const int n = static_cast<int>(arm.joints.size());
  if (n == 0) throw Error("robot '" + robot.name + "': the arm has no joints");
  std::vector<double> lower(n), upper(n), start(n);
  std::string base;
  for (int i = 0; i < n; ++i) {
    const int j = robot.JointIndex(arm.joints[i]);
    if (j < 0) throw Error("robot '" + robot.name + "' has no joint '" + arm.joints[i] + "'");
    const RobotJoint& joint = robot.joints[j];
    if (!joint.revolute) {
      throw Error("robot '" + robot.name + "': arm joint '" + joint.name + "' is not revolute");
    }
    if (i == 0) base = joint.parent_link;
    lower[i] = joint.lower;
    upper[i] = joint.upper;
    const auto it = previous.find(joint.name);
    const double p = it != previous.end() && std::isfinite(it->second) ? it->second : 0.0;
    start[i] = std::clamp(p, lower[i], upper[i]);
  }

  RetargetResult result;
  result.upper_arm_error = result.forearm_error = std::numeric_limits<double>::quiet_NaN();
  const auto set_posture = [&](const std::vector<double>& q) {
    for (int i = 0; i < n; ++i) result.posture[arm.joints[i]] = q[i];
  };
  set_posture(start);

  ArmChains chains;
  chains.shoulder = ChainTo(robot, base, arm.shoulder_link, arm.joints, previous);
  chains.elbow = ChainTo(robot, base, arm.elbow_link, arm.joints, previous);
  chains.wrist = ChainTo(robot, base, arm.wrist_link, arm.joints, previous);
  {
    const Eigen::Vector3d s = ChainOrigin(chains.shoulder, start.data());
    const Eigen::Vector3d e = ChainOrigin(chains.elbow, start.data());
    const Eigen::Vector3d w = ChainOrigin(chains.wrist, start.data());
    if ((e - s).norm() < 1e-6 || (w - e).norm() < 1e-6) {
      throw Error("robot '" + robot.name +
                  "': the arm's shoulder, elbow and wrist links must be apart");
    }
  }

  const Eigen::Matrix3d base_from_camera = arm.base_from_body * options.robot_from_camera;
  const Eigen::Vector3d u = base_from_camera * upper_arm_in_cam;
  const Eigen::Vector3d f = base_from_camera * forearm_in_cam;
  if (!u.allFinite() || !f.allFinite() || u.norm() < 1e-12 || f.norm() < 1e-12 ||
      !std::isfinite(options.continuity_weight)) {
    return result;
  }
  const RetargetCost cost{&chains, u.normalized(), f.normalized(), start,
                          options.continuity_weight};

  const auto errors = [&](const std::vector<double>& q) {
    const Eigen::Vector3d s = ChainOrigin(chains.shoulder, q.data());
    const Eigen::Vector3d e = ChainOrigin(chains.elbow, q.data());
    const Eigen::Vector3d w = ChainOrigin(chains.wrist, q.data());
    return std::make_pair(Angle(e - s, cost.upper_arm), Angle(w - e, cost.forearm));
  };
  // The continuity term picks the branch and holds the joints that do not
  // move the elbow or wrist, but it also biases the match (by about
  // w^2 |q - previous|, a degree or more after a large move). So polish:
  // solve again pulled towards that answer instead, with a tenth of the
  // weight, which removes the bias and keeps the choice.
  const auto polish = [&](const Solution& s) {
    if (!std::isfinite(s.cost)) return s;
    RetargetCost polish_cost = cost;
    polish_cost.previous = s.q;
    polish_cost.weight *= 0.1;
    Solution p = Solve(polish_cost, s.q, lower, upper, options.max_iterations);
    if (!std::isfinite(p.cost)) return s;
    p.cost = cost.Cost(p.q);
    return p;
  };

  Solution best = Solve(cost, start, lower, upper, options.max_iterations);
  Solution polished = polish(best);
  // From the previous posture the solver may stop in a local minimum (the
  // limits make the angles' domain a box, not a sphere). When it does not
  // match the person, restart from the best few points of a coarse grid over
  // the joints that move the elbow or wrist, and keep the lowest cost.
  constexpr double kMatched = 0.01 * M_PI / 180;
  // 6 seeds miss 2 of 2000 random R2 postures, each from the one before
  // and without continuity (worst 1.8 degrees); 4 miss 8, 8 miss 1.
  constexpr int kSeeds = 6;
  const auto [upper_error, fore_error] = errors(polished.q);
  if (!(std::max(upper_error, fore_error) <= kMatched)) {
    // A short run from each seed tells the basins apart; only the most
    // promising one is solved to the end (40% faster, as good).
    const int short_run = std::min(15, options.max_iterations);
    Solution candidate;
    for (const auto& seed : GridSeeds(cost, chains, start, lower, upper, kSeeds)) {
      Solution s = Solve(cost, seed.second, lower, upper, short_run);
      if (s.cost < candidate.cost) candidate = std::move(s);
    }
    if (candidate.cost < 1.5 * best.cost) {
      candidate = Solve(cost, candidate.q, lower, upper, options.max_iterations);
      if (candidate.cost < best.cost) {
        best = std::move(candidate);
        polished = polish(best);
      }
    }
  }
  best = std::move(polished);
  if (!std::isfinite(best.cost)) return result;  // every solve failed: previous, clamped
  set_posture(best.q);
  std::tie(result.upper_arm_error, result.forearm_error) = errors(best.q);
  result.converged = best.converged;
  return result;
}

}  // namespace mimic
