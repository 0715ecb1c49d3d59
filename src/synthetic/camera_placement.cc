#include "mimic/synthetic/camera_placement.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/text_format.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

// The unit normal of the chain's plane; for a straight chain, the
// horizontal direction across it; for a vertical straight chain, any
// direction across it.
Eigen::Vector3d ChainNormal(const std::vector<Eigen::Vector3d>& chain, const Eigen::Vector3d& up) {
  const Eigen::Vector3d along = chain.back() - chain.front();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (size_t i = 1; i + 1 < chain.size(); ++i) {
    normal += (chain[i] - chain[i - 1]).cross(chain[i + 1] - chain[i]);
  }
  const double scale = along.squaredNorm();
  if (normal.norm() > 1e-3 * scale) return normal.normalized();
  normal = along.cross(up);
  if (normal.norm() > 1e-3 * along.norm()) return normal.normalized();
  return along.unitOrthogonal();
}

}  // namespace

bool ArmPlanePlacement::IsValid(std::string* why) const {
  std::string problem;
  if (!(arm_pixels > 0 && std::isfinite(arm_pixels))) {
    problem = "arm_pixels must be positive, got " + FormatNumber(arm_pixels);
  } else if (!(margin_pixels >= 0 && std::isfinite(margin_pixels))) {
    problem = "margin_pixels must be >= 0, got " + FormatNumber(margin_pixels);
  } else if (!(min_depth > 0 && std::isfinite(min_depth))) {
    problem = "min_depth must be positive, got " + FormatNumber(min_depth);
  }
  if (why) *why = problem;
  return problem.empty();
}

Rigid3d PlaceCameraOnArmPlane(const Camera& camera, const PlacementInput& input,
                              const ArmPlanePlacement& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  const std::vector<Eigen::Vector3d>& chain = input.chain;
  if (chain.size() < 2) throw Error("the arm needs at least two joints");
  double arm_length = 0;
  for (size_t i = 1; i < chain.size(); ++i) arm_length += (chain[i] - chain[i - 1]).norm();
  if (!(arm_length > 1e-6)) throw Error("the arm's joints coincide in the first frame");

  // Axes: z on the plane's normal, pointing from the camera towards the
  // body (so the arm is seen from outside); image down (y) against the
  // projected world up; x completes a right-handed frame.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : chain) centre += p;
  centre /= static_cast<double>(chain.size());
  Eigen::Vector3d z = ChainNormal(chain, input.world_up);
  if ((input.body - centre).dot(z) < 0) z = -z;
  Eigen::Vector3d down = -(input.world_up - input.world_up.dot(z) * z);
  if (down.norm() < 1e-6) down = z.unitOrthogonal();  // looking straight down or up
  const Eigen::Vector3d y = down.normalized();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d cam_from_world_rotation;
  cam_from_world_rotation.row(0) = x.transpose();
  cam_from_world_rotation.row(1) = y.transpose();
  cam_from_world_rotation.row(2) = z.transpose();

  // Distance: the frame-0 chain lies at depth d, where fx * length / d
  // pixels is the straight arm's length.
  const double depth = camera.fx * arm_length / options.arm_pixels;
  const Eigen::Vector3d unshifted = centre - depth * z;  // camera centre before the shift

  // The shift (sx, sy) across the image plane keeps every depth, so each
  // joint bounds it on each axis separately: margin <= f (X - s) / Z + c <=
  // size - 1 - margin.
  double low[2] = {-std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity()};
  double high[2] = {std::numeric_limits<double>::infinity(),
                    std::numeric_limits<double>::infinity()};
  const double f[2] = {camera.fx, camera.fy}, c[2] = {camera.cx, camera.cy};
  const double size[2] = {static_cast<double>(camera.width), static_cast<double>(camera.height)};
  for (size_t k = 0; k < input.joints.size(); ++k) {
    for (const Eigen::Vector3d& p : input.joints[k]) {
      const Eigen::Vector3d q = cam_from_world_rotation * (p - unshifted);
      if (q.z() < options.min_depth) {
        throw Error("a joint comes within " + FormatNumber(options.min_depth) +
                    " m of the camera at frame " + std::to_string(k) +
                    " (lower arm_pixels to move the camera back)");
      }
      for (int a = 0; a < 2; ++a) {
        const double margin = options.margin_pixels + f[a] * input.limb_radius / q.z();
        low[a] = std::max(low[a], q[a] - (size[a] - 1 - margin - c[a]) * q.z() / f[a]);
        high[a] = std::min(high[a], q[a] - (margin - c[a]) * q.z() / f[a]);
      }
    }
  }
  Eigen::Vector2d shift;
  for (int a = 0; a < 2; ++a) {
    if (!(low[a] <= high[a])) {
      throw Error(std::string("the arm's motion does not fit the image ") +
                  (a == 0 ? "width" : "height") + " at arm_pixels " +
                  FormatNumber(options.arm_pixels) + " (lower arm_pixels)");
    }
    shift[a] = 0.5 * (low[a] + high[a]);  // the most room on both sides
  }
  const Eigen::Vector3d camera_centre = unshifted + shift.x() * x + shift.y() * y;
  const Rigid3d cam_from_world(cam_from_world_rotation, -(cam_from_world_rotation * camera_centre));

  // The pinhole bounds above ignore distortion: check the real projection.
  for (size_t k = 0; k < input.joints.size(); ++k) {
    for (const Eigen::Vector3d& p : input.joints[k]) {
      const Eigen::Vector2d uv = camera.Project(Eigen::Vector3d(cam_from_world * p));
      if (!(uv.x() >= 0 && uv.y() >= 0 && uv.x() <= size[0] - 1 && uv.y() <= size[1] - 1)) {
        throw Error("with the camera's distortion a joint leaves the image at frame " +
                    std::to_string(k) + " (lower arm_pixels)");
      }
    }
  }
  return cam_from_world;
}

}  // namespace mimic
