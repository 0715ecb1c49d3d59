// Where a synthetic camera looks at motion-capture motion from: on the
// normal of the plane of the first frame's arm, so that both links lie
// parallel to the image plane in frame 0 (the seed's initialisation
// assumption), far enough for the straight arm to be `arm_pixels` long, and
// shifted across the image plane so that every joint of every frame stays
// inside the image. Image up is the skeleton's up, projected.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/core/geometry.h"

namespace mimic {

struct ArmPlanePlacement {
  double arm_pixels = 300;    // the straight arm's length in the image at frame 0
  double margin_pixels = 10;  // kept free between a limb's surface and the image border
  double min_depth = 0.1;     // metres: nearer joints are refused
  // False, with the offending option named in *WHY, when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

// What the placement looks at, in the skeleton's world frame (metres).
struct PlacementInput {
  // The arm's chain at frame 0, shoulder first (shoulder, elbow, wrist...).
  std::vector<Eigen::Vector3d> chain;
  // Every joint of every frame that must stay in the image: [frame][joint].
  std::vector<std::vector<Eigen::Vector3d>> joints;
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitY();
  // A point of the body (the skeleton's root at frame 0): the camera looks
  // at the arm from the side away from it.
  Eigen::Vector3d body = Eigen::Vector3d::Zero();
  double limb_radius = 0;  // metres: the thickest limb, kept inside too
};

// The camera's pose, cam_from_world. Throws mimic::Error saying why (the
// motion spans more than the image at this arm_pixels, a joint comes nearer
// than min_depth, the chain is degenerate) when no placement keeps the arm
// in view.
Rigid3d PlaceCameraOnArmPlane(const Camera& camera, const PlacementInput& input,
                              const ArmPlanePlacement& options);

}  // namespace mimic
