#include "mimic/tracking/motion_blur.h"

#include <algorithm>
#include <cmath>

#include "mimic/core/check.h"

namespace mimic {
namespace {

// d pixel / d (a, b) for the surface point P + a e1 + b e2 of a link at
// CAM_FROM_LINK: the tangent plane's image in one view.
Eigen::Matrix2d TangentToPixels(const Camera& camera, const Rigid3d& cam_from_link,
                                const Eigen::Vector3d& point,
                                const Eigen::Matrix<double, 3, 2>& tangent) {
  return ProjectionJacobian(camera, cam_from_link * point) * cam_from_link.rotation * tangent;
}

}  // namespace

BlurLengths MotionBlurredReferences(std::vector<PointObservation>* observations, int link,
                                    const Rigid3d& before, const Rigid3d& now, double exposure,
                                    double exposure_of_reference, int levels,
                                    bool reference_moves) {
  MIMIC_CHECK(levels >= 1 && levels <= kMaxPyramidLevels);
  std::vector<double> frame, reference;
  for (PointObservation& o : *observations) {
    o.blurred_levels = 0;
    o.frame_path.setZero();
    o.exposure_path.setZero();
    const ObservationPoint& p = *o.source;
    if (!p.reference || exposure <= 0) continue;
    const ReferenceFrame& ref = *p.reference;
    const Camera& camera = ref.pyramid.camera(0);
    const Eigen::Vector2d at = camera.Project(now * p.point_in_link);
    const Eigen::Vector2d path = exposure * (at - camera.Project(before * p.point_in_link));
    if (!path.allFinite()) continue;
    // The path in the reference frame: through the tangent plane, which the
    // two views map to the image by their Jacobians.
    const Eigen::Vector3d& n = p.normal_in_link;
    Eigen::Matrix<double, 3, 2> tangent;
    tangent.col(0) = n.unitOrthogonal();
    tangent.col(1) = n.cross(tangent.col(0));
    const Rigid3d& then = ref.pose.cam_from_link[size_t(link)];
    const Eigen::Matrix2d seen_now = TangentToPixels(camera, now, p.point_in_link, tangent);
    const Eigen::Matrix2d seen_then = TangentToPixels(camera, then, p.point_in_link, tangent);
    // Nearly edge on (one direction of the plane foreshortened ten times
    // more than the other): no usable map.
    if (!(std::fabs(seen_now.determinant()) > 0.1 * seen_now.squaredNorm())) continue;
    const Eigen::Vector2d path_then = seen_then * seen_now.inverse() * path;
    if (!path_then.allFinite()) continue;
    if (ref.one_frame_away.cam_from_link.empty()) {
      if (reference_moves) o.frame_path = path * (exposure_of_reference / exposure);
    } else {
      const Eigen::Vector2d own =
          exposure_of_reference *
          (camera.Project(then * p.point_in_link) -
           camera.Project(ref.one_frame_away.cam_from_link[size_t(link)] * p.point_in_link));
      const Eigen::Vector2d seen = seen_now * seen_then.inverse() * own;
      if (seen.allFinite()) o.frame_path = seen;
    }
    reference.push_back(o.frame_path.norm());
    frame.push_back(path.norm());
    o.exposure_path = path;
    const Eigen::Vector3d point_then = then * p.point_in_link;
    const int usable = std::min({levels, ref.pyramid.levels(), int(p.intensity.size())});
    for (int level = 0; level < usable; ++level) {
      const double scale = 1.0 / double(1 << level);
      const Eigen::Vector2d step = path_then * scale;
      const double length = step.norm();
      if (length < 0.5) {
        o.blurred[size_t(level)] = p.intensity[size_t(level)];
      } else {
        // Samples a pixel or less apart along the path, centred on the point.
        const int samples = int(std::ceil(length)) + 1;
        const Eigen::Vector2d centre = ref.pyramid.camera(level).Project(point_then);
        double sum = 0;
        for (int s = 0; s < samples; ++s) {
          const double t = double(s) / (samples - 1) - 0.5;
          sum += SampleBilinear(ref.pyramid.image(level), centre + t * step);
        }
        o.blurred[size_t(level)] = float(sum / samples);
      }
      o.blurred_levels = level + 1;
    }
  }
  auto median = [](std::vector<double>& v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  return {median(frame), median(reference)};
}

void KeepWithinOutline(std::vector<PointObservation>* observations, int link,
                       const VisibilityView& view, const Camera& camera, const Rigid3d& seen_from) {
  auto shows_link = [&](const Eigen::Vector2d& at) {
    const int u = int(std::lround(at.x())), v = int(std::lround(at.y()));
    return u >= 0 && v >= 0 && u < view.link_id.cols && v < view.link_id.rows &&
           view.link_id.at<int>(v, u) == link;
  };
  std::vector<PointObservation> kept;
  kept.reserve(observations->size());
  for (PointObservation& o : *observations) {
    const Eigen::Vector2d at = camera.Project(seen_from * o.source->point_in_link);
    const Eigen::Vector2d a = o.exposure_path / 2, b = o.frame_path / 2;
    if (shows_link(at + a + b) && shows_link(at + a - b) && shows_link(at - a + b) &&
        shows_link(at - a - b)) {
      kept.push_back(std::move(o));
    }
  }
  *observations = std::move(kept);
}

}  // namespace mimic
