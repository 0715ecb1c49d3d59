// A robot posture: angle (radians) per revolute joint name; absent joints are
// at 0. Its own header so that code that only passes postures along (the
// command stream) need not see the robot model.
#pragma once

#include <map>
#include <string>

namespace mimic {

using Posture = std::map<std::string, double>;

}  // namespace mimic
