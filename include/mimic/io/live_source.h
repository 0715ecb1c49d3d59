// Reads a live FrameSource (a camera) on its own thread, so that the tracker
// always gets the newest frame, already converted, the moment it asks: the
// capture keeps pace with the camera however long a frame takes to track.
// One frame is held at a time; a newer one replaces it and the replaced one
// counts as dropped. Memory and latency stay bounded (one held frame plus
// the driver's buffers) whatever the tracker's speed.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "mimic/io/frame_source.h"

namespace mimic {

class LatestFrameSource : public FrameSource {
 public:
  // Starts reading SOURCE at once. Next() gives up waiting, returning kEnd,
  // when *CANCEL becomes true (a signal handler's flag; may be null).
  explicit LatestFrameSource(std::unique_ptr<FrameSource> source,
                             const std::atomic<bool>* cancel = nullptr);
  ~LatestFrameSource() override;  // Stop()
  LatestFrameSource(const LatestFrameSource&) = delete;
  LatestFrameSource& operator=(const LatestFrameSource&) = delete;

  // The newest frame not handed over yet, waiting for one if needed.
  // Frame::dropped_before counts every frame lost since the previous one
  // handed over: here, in the source, or by the driver (gaps in
  // Frame::index). kEnd once the source has ended and its last frame was
  // handed over, with the source's reason in `error`.
  FrameStatus Next(Frame* frame, std::string* error = nullptr) override;
  int FrameCount() const override { return -1; }
  double Fps() const override { return source_->Fps(); }
  std::string Description() const override { return source_->Description(); }

  // Ends the capture: cancels the source's waiting Next() and joins the
  // thread. Next() returns kEnd afterwards.
  void Stop();

  // The wrapped source; use what changes while streaming only after Next()
  // returned kEnd or after Stop().
  const FrameSource& source() const { return *source_; }
  int64_t dropped_total() const;  // the sum of Frame::dropped_before handed over

 private:
  void Run();

  std::unique_ptr<FrameSource> source_;
  const std::atomic<bool>* cancel_;
  std::thread thread_;
  std::once_flag stopped_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  bool stop_ = false;   // guarded by mutex_
  bool ended_ = false;  // the source returned kEnd
  std::string end_error_;
  bool have_frame_ = false;
  Frame frame_;
  FrameStatus frame_status_ = FrameStatus::kOk;
  std::string frame_error_;
  int last_index_ = -1;  // of the frame handed over last
  int64_t dropped_total_ = 0;
};

}  // namespace mimic
