#include "mimic/io/live_source.h"

#include <chrono>
#include <exception>
#include <utility>

namespace mimic {

LatestFrameSource::LatestFrameSource(std::unique_ptr<FrameSource> source,
                                     const std::atomic<bool>* cancel)
    : source_(std::move(source)), cancel_(cancel) {
  thread_ = std::thread(&LatestFrameSource::Run, this);
}

LatestFrameSource::~LatestFrameSource() { Stop(); }

void LatestFrameSource::Stop() {
  std::call_once(stopped_, [this] {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    source_->Cancel();
    thread_.join();
    std::lock_guard<std::mutex> lock(mutex_);
    if (!ended_) {
      ended_ = true;
      end_error_ = "interrupted";
    }
  });
}

void LatestFrameSource::Run() {
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stop_) return;
    }
    // Read outside the lock: the wait for the camera must not block Next().
    Frame frame;
    std::string error;
    FrameStatus status;
    try {
      status = source_->Next(&frame, &error);
    } catch (const std::exception& e) {  // would end the process on this thread
      status = FrameStatus::kEnd;
      error = e.what();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (status == FrameStatus::kEnd) {
      ended_ = true;
      end_error_ = error;
      changed_.notify_all();
      return;
    }
    // A frame not taken yet is replaced: Next() finds the gap in the indices.
    frame_ = std::move(frame);
    frame_status_ = status;
    frame_error_ = std::move(error);
    have_frame_ = true;
    changed_.notify_all();
  }
}

FrameStatus LatestFrameSource::Next(Frame* frame, std::string* error) {
  std::unique_lock<std::mutex> lock(mutex_);
  // Short waits, so that a signal's flag is seen promptly.
  while (!have_frame_ && !ended_) {
    if (cancel_ != nullptr && cancel_->load()) {
      if (error != nullptr) *error = "interrupted";
      return FrameStatus::kEnd;
    }
    changed_.wait_for(lock, std::chrono::milliseconds(20));
  }
  if (!have_frame_) {
    if (error != nullptr) *error = end_error_;
    return FrameStatus::kEnd;
  }
  *frame = std::move(frame_);
  have_frame_ = false;
  if (error != nullptr) *error = frame_error_;
  // The index gap covers the source's drops and the frames replaced here
  // (sources number their first frame 0); without a gap, the source's count.
  if (frame->index > last_index_) frame->dropped_before = frame->index - last_index_ - 1;
  last_index_ = frame->index;
  dropped_total_ += frame->dropped_before;
  return frame_status_;
}

int64_t LatestFrameSource::dropped_total() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_total_;
}

}  // namespace mimic
