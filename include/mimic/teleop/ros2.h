// Robot commands as ROS 2 messages, over DDS without ROS: a plain Cyclone DDS
// program that follows ROS 2's naming and encoding (as rmw_cyclonedds does)
// is read by any ROS 2 node as the ROS message. Only src/teleop/ros2_dds.cc
// sees DDS; built without Cyclone DDS (MIMIC_WITH_DDS=OFF), these throw.
//
// What goes on the wire, for `ros2:TOPIC` (TOPIC a ROS name such as
// /joint_states):
//   DDS topic   "rt" + TOPIC ("rt/joint_states")
//   type        sensor_msgs::msg::dds_::JointState_ (sensor_msgs/msg/JointState),
//               plain CDR (XCDR1), its RIHS01 type hash in the endpoints' USER_DATA
//   QoS         ROS 2's default: reliable, volatile, keep last 10
//   domain      ROS_DOMAIN_ID (default 0)
//   message     name: the URDF's joints; position (rad); velocity (rad/s);
//               effort empty; header.stamp: the frame's capture time on the
//               system clock; header.frame_id empty
#pragma once

#include <memory>
#include <string>

#include "mimic/teleop/command_stream.h"

namespace mimic {

// True when mimic was built with Cyclone DDS.
bool Ros2Available();

// "ros2:/joint_states" -> "/joint_states" (a leading '/' is added when
// missing). Throws mimic::Error naming URL when it is not `ros2:` followed by
// a valid ROS topic name (letters, digits, '_' and '/' separated names).
std::string Ros2TopicOf(const std::string& url);

// True when URL names a ROS 2 topic (starts with "ros2:").
bool IsRos2Url(const std::string& url);

// sensor_msgs/msg/JointState's RIHS01 type hash, as ROS 2 Iron and later
// compute it (python/mimic_analysis/ros2_type_hash.py recomputes it).
extern const char kJointStateTypeHash[];

// The domain of ROS_DOMAIN_ID: 0 when unset; throws mimic::Error naming the
// variable when it is not an integer from 0 to 232.
int Ros2DomainId();

class Ros2JointStatePublisher {
 public:
  // Joins the domain and creates the writer, then waits up to
  // WAIT_FOR_SUBSCRIBER_S for a subscriber to match, so that a listener
  // started first misses no message. Throws mimic::Error naming URL when the
  // topic is malformed or DDS cannot create its entities.
  explicit Ros2JointStatePublisher(const std::string& url, double wait_for_subscriber_s = 1.0);
  ~Ros2JointStatePublisher();
  Ros2JointStatePublisher(const Ros2JointStatePublisher&) = delete;
  Ros2JointStatePublisher& operator=(const Ros2JointStatePublisher&) = delete;

  // Publishes COMMAND's joints, velocities and stamp. A command without
  // joints (before the first good frame) is not published. Never throws for
  // a failed write: those are counted by send_errors().
  void Send(const RobotCommand& command);

  int send_errors() const { return send_errors_; }
  int sent() const { return sent_; }  // messages written, failed or not
  int matched_subscribers() const;
  const std::string& url() const { return url_; }

 private:
  struct Dds;
  std::string url_;
  std::unique_ptr<Dds> dds_;
  int send_errors_ = 0, sent_ = 0;
};

class Ros2JointStateSubscriber {
 public:
  // Throws mimic::Error naming URL when the topic is malformed or DDS cannot
  // create its entities.
  explicit Ros2JointStateSubscriber(const std::string& url);
  ~Ros2JointStateSubscriber();
  Ros2JointStateSubscriber(const Ros2JointStateSubscriber&) = delete;
  Ros2JointStateSubscriber& operator=(const Ros2JointStateSubscriber&) = delete;

  // Waits up to TIMEOUT_SECONDS (< 0: forever) for the next message, as a
  // command: joints from name and position, velocities when given, stamp
  // from the header, sequence counting the messages received, status "ok".
  // False with the reason in *ERROR on a timeout ("timed out ...") or a
  // message whose names and positions disagree.
  bool Receive(RobotCommand* out, double timeout_seconds, std::string* error);

 private:
  struct Dds;
  std::string url_;
  std::unique_ptr<Dds> dds_;
  [[maybe_unused]] uint64_t received_ = 0;  // unused without DDS (ros2_absent.cc)
};

}  // namespace mimic
