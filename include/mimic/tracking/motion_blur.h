// Motion blur in the likelihood. A camera integrates light over its
// exposure: while a link moves, the pixel where an observation point is at
// the frame's time shows, over the exposure, the surface points that pass
// it, so its intensity is the mean of the reference along the point's path
// through the image, not the point's own reference intensity. With the
// exposure known (a fraction of the frame interval: 0.5 is a 180-degree
// shutter), each point's reference is replaced by that mean, taken in the
// frame its reference came from along the path mapped there through the
// surface's tangent plane. The estimator then compares like with like.
#pragma once

#include <vector>

#include "mimic/core/geometry.h"
#include "mimic/tracking/ml_estimator.h"
#include "mimic/tracking/observation_points.h"

namespace mimic {

// Fills each observation's `blurred` references for the first LEVELS levels
// (PointObservation::ReferenceIntensity) and its `frame_path`: the link is at
// NOW at the frame's time (where its points are seen) and was at BEFORE,
// EXPOSURE frame intervals earlier (the exposure over the frame interval,
// divided by the intervals between BEFORE and NOW); the reference's own
// path is over EXPOSURE_OF_REFERENCE times the interval to its
// `one_frame_away` pose; while that is unknown, with REFERENCE_MOVES, the
// same as this frame's, else none (a sharp reference). A point whose path is
// shorter than half a pixel at a level keeps its reference there; one whose
// surface is seen nearly edge on keeps both.
struct BlurLengths {     // the median over the points, pixels at level 0
  double frame = 0;      // of the paths over this frame's exposure
  double reference = 0;  // of those over the reference's own (frame_path)
};
BlurLengths MotionBlurredReferences(std::vector<PointObservation>* observations, int link,
                                    const Rigid3d& before, const Rigid3d& now, double exposure,
                                    double exposure_of_reference, int levels,
                                    bool reference_moves = false);

// Keeps the observations whose pixel, mixed along both paths (this frame's
// exposure and the reference's), stays on LINK in VIEW (the model rendered
// with the link at SEEN_FROM): near an outline, blur mixes the link with
// what is beside it.
void KeepWithinOutline(std::vector<PointObservation>* observations, int link,
                       const VisibilityView& view, const Camera& camera, const Rigid3d& seen_from);

}  // namespace mimic
