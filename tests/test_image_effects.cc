#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "mimic/core/error.h"
#include "mimic/model/mesh.h"
#include "mimic/model/render.h"
#include "mimic/synthetic/image_effects.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

const std::string kVtest = std::string(MIMIC_OPENCV_SAMPLES_DIR) + "/vtest.avi";

// A fresh folder per test: ctest runs the tests of this file in parallel.
fs::path TestDir() {
  const fs::path dir = fs::path(MIMIC_TEST_TMP_DIR) / "image_effects" /
                       ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

cv::Mat RandomImage(int type, unsigned seed) {
  cv::Mat image(24, 32, type);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, 0, 255);
  return image;
}

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

// ---- Illumination drift ----

TEST(IlluminationDrift, IsExactAtBothEndsAndLinearBetween) {
  IlluminationDrift drift;
  drift.gain_start = 0.8;
  drift.gain_end = 1.3;
  drift.offset_start = -10;
  drift.offset_end = 25;
  EXPECT_TRUE(drift.Active());
  EXPECT_TRUE(drift.IsValid());
  const int frames = 51;
  EXPECT_EQ(drift.GainAt(0, frames), 0.8);
  EXPECT_EQ(drift.GainAt(frames - 1, frames), 1.3);
  EXPECT_EQ(drift.OffsetAt(0, frames), -10);
  EXPECT_EQ(drift.OffsetAt(frames - 1, frames), 25);
  for (int k = 0; k < frames; ++k) {
    const double t = k / 50.0;
    EXPECT_NEAR(drift.GainAt(k, frames), 0.8 + 0.5 * t, 1e-12) << k;
    EXPECT_NEAR(drift.OffsetAt(k, frames), -10 + 35 * t, 1e-12) << k;
  }
  // Outside the clip the ends hold; a one-frame clip has the start values.
  EXPECT_EQ(drift.GainAt(-3, frames), 0.8);
  EXPECT_EQ(drift.GainAt(frames + 7, frames), 1.3);
  EXPECT_EQ(drift.GainAt(0, 1), 0.8);
  EXPECT_EQ(drift.OffsetAt(0, 1), -10);
}

TEST(IlluminationDrift, OffByDefaultAndThenExactlyNeutral) {
  const IlluminationDrift drift;
  EXPECT_FALSE(drift.Active());
  for (int k = 0; k < 100; ++k) {
    EXPECT_EQ(drift.GainAt(k, 100), 1.0);
    EXPECT_EQ(drift.OffsetAt(k, 100), 0.0);
  }
  IlluminationDrift constant;
  constant.gain_start = constant.gain_end = 0.7;  // not drifting, but a gain all the same
  EXPECT_TRUE(constant.Active());
  for (int k = 0; k < 100; ++k) EXPECT_EQ(constant.GainAt(k, 100), 0.7);
}

TEST(IlluminationDrift, ImageValuesBecomeGainTimesValuePlusOffset) {
  for (int type : {CV_32FC3, CV_32FC1}) {
    const cv::Mat original = RandomImage(type, 7);
    cv::Mat image = original.clone();
    ApplyIllumination(&image, 1.25, -12.5);
    ASSERT_EQ(image.type(), type);
    const float* in = original.ptr<float>();
    const float* out = image.ptr<float>();
    for (size_t i = 0; i < original.total() * original.channels(); ++i) {
      ASSERT_EQ(out[i], static_cast<float>(1.25 * in[i] - 12.5)) << i;
    }
    // Not clamped: quantisation saturates later.
    double lowest, highest;
    cv::minMaxLoc(image.reshape(1), &lowest, &highest);
    EXPECT_LT(lowest, 0);
    EXPECT_GT(highest, 255);
  }
  // On a region of interest only that region changes.
  cv::Mat whole(10, 10, CV_32FC3, cv::Scalar::all(100));
  cv::Mat roi = whole(cv::Rect(2, 3, 4, 5));
  ApplyIllumination(&roi, 2, 0);
  EXPECT_EQ(whole.at<cv::Vec3f>(4, 3), cv::Vec3f(200, 200, 200));
  EXPECT_EQ(whole.at<cv::Vec3f>(0, 0), cv::Vec3f(100, 100, 100));
}

TEST(IlluminationDrift, NeutralLeavesTheImageUntouched) {
  const cv::Mat original = RandomImage(CV_32FC3, 3);
  cv::Mat image = original.clone();
  const IlluminationDrift drift;
  ApplyIllumination(&image, drift.GainAt(5, 10), drift.OffsetAt(5, 10));
  EXPECT_EQ(std::memcmp(image.data, original.data, original.total() * original.elemSize()), 0);
}

TEST(IlluminationDrift, AnInvalidFieldIsNamed) {
  std::string why = "stale";
  EXPECT_TRUE(IlluminationDrift{}.IsValid(&why));
  EXPECT_EQ(why, "");
  IlluminationDrift drift;
  drift.gain_start = 0;
  EXPECT_FALSE(drift.IsValid(&why));
  EXPECT_EQ(why, "illumination.gain_start must be > 0, got 0");
  drift = {};
  drift.gain_end = -1;
  EXPECT_FALSE(drift.IsValid(&why));
  EXPECT_EQ(why, "illumination.gain_end must be > 0, got -1");
  drift = {};
  drift.gain_end = INFINITY;
  EXPECT_FALSE(drift.IsValid(&why));
  EXPECT_NE(why.find("illumination.gain_end"), std::string::npos) << why;
  drift = {};
  drift.offset_end = std::nan("");
  EXPECT_FALSE(drift.IsValid(&why));
  EXPECT_NE(why.find("illumination.offset_end must be finite"), std::string::npos) << why;
  drift = {};
  drift.offset_start = -300;  // dark, but a valid offset
  EXPECT_TRUE(drift.IsValid(&why)) << why;
}

// ---- Motion blur ----

TEST(MotionBlur, OffByDefaultIsTheFrameItself) {
  const MotionBlur blur;
  EXPECT_FALSE(blur.Active());
  EXPECT_TRUE(blur.IsValid());
  EXPECT_EQ(blur.SampleTimes(12), std::vector<double>{12.0});
  MotionBlur no_shutter;
  no_shutter.samples = 5;  // an exposure of no time is one render
  EXPECT_FALSE(no_shutter.Active());
  EXPECT_EQ(no_shutter.SampleTimes(3), std::vector<double>{3.0});
  MotionBlur one_sample;
  one_sample.shutter = 0.5;
  EXPECT_EQ(one_sample.SampleTimes(3), std::vector<double>{3.0});
}

TEST(MotionBlur, SampleTimesAreCentredOnTheFrameAndSpanTheShutter) {
  MotionBlur blur;
  blur.samples = 5;
  blur.shutter = 0.5;
  EXPECT_TRUE(blur.Active());
  EXPECT_EQ(blur.SampleTimes(10), (std::vector<double>{9.75, 9.875, 10, 10.125, 10.25}));
  for (int samples : {2, 3, 4, 7, 64}) {
    for (double shutter : {0.1, 0.6, 1.0}) {
      blur.samples = samples;
      blur.shutter = shutter;
      const std::vector<double> t = blur.SampleTimes(40);
      ASSERT_EQ(t.size(), size_t(samples));
      EXPECT_NEAR(t.back() - t.front(), shutter, 1e-12);
      double mean = 0;
      for (size_t i = 0; i < t.size(); ++i) {
        mean += t[i] / samples;
        EXPECT_NEAR(t[i] + t[t.size() - 1 - i], 80, 1e-12) << "symmetric about the frame";
        if (i > 0) {
          EXPECT_NEAR(t[i] - t[i - 1], shutter / (samples - 1), 1e-12);
        }
      }
      EXPECT_NEAR(mean, 40, 1e-12);
      if (samples % 2 == 1) {
        EXPECT_EQ(t[samples / 2], 40.0);
      }
    }
  }
}

TEST(MotionBlur, AnInvalidFieldIsNamed) {
  std::string why = "stale";
  MotionBlur blur;
  blur.samples = 0;
  EXPECT_FALSE(blur.IsValid(&why));
  EXPECT_EQ(why, "motion_blur.samples must be >= 1, got 0");
  blur.samples = 65;
  EXPECT_FALSE(blur.IsValid(&why));
  EXPECT_EQ(why, "motion_blur.samples must be <= 64, got 65");
  blur.samples = 8;
  blur.shutter = 1.5;
  EXPECT_FALSE(blur.IsValid(&why));
  EXPECT_EQ(why, "motion_blur.shutter must be in [0, 1], got 1.5");
  blur.shutter = -0.1;
  EXPECT_FALSE(blur.IsValid(&why));
  EXPECT_EQ(why, "motion_blur.shutter must be in [0, 1], got -0.1");
  blur.shutter = std::nan("");
  EXPECT_FALSE(blur.IsValid(&why));
  EXPECT_NE(why.find("motion_blur.shutter"), std::string::npos) << why;
  blur.shutter = 1;
  EXPECT_TRUE(blur.IsValid(&why));
  EXPECT_EQ(why, "");
}

TEST(MotionBlur, OneImageAveragesToItselfBitForBit) {
  const cv::Mat image = RandomImage(CV_32FC3, 11);
  const cv::Mat mean = AverageImages({image});
  EXPECT_TRUE(Identical(mean, image));
  EXPECT_NE(mean.data, image.data) << "a copy";
}

// A bar (a cylinder lying along x) sliding down the image: `frame` frames
// move it 1 cm.
struct SlidingBar {
  Camera camera;
  Model model;
  SlidingBar() {
    camera.width = 160;
    camera.height = 120;
    camera.fx = camera.fy = 200;
    camera.cx = 79.5;
    camera.cy = 59.5;
    Link link;
    link.name = "bar";
    link.joint = "j";
    link.length = 0.3;
    link.mesh = MakeTruncatedCone(0.3, 0.03, 0.03);
    model.links.push_back(link);
  }
  ModelPose At(double frame) const {
    return {{Rigid3d::FromVectors(Eigen::Vector3d(0, M_PI / 2, 0),
                                  Eigen::Vector3d(-0.15, -0.05 + 0.01 * frame, 1))}};
  }
};

TEST(MotionBlur, BlurredImageIsTheMeanOfItsSubFrameRenders) {
  const SlidingBar bar;
  const Renderer renderer(bar.camera);
  LinkAppearance look;
  look.color = cv::Scalar(40, 160, 250);
  const cv::Mat background(bar.camera.height, bar.camera.width, CV_32FC3, cv::Scalar(5, 10, 15));
  auto render = [&](double t) {
    return renderer.Render(bar.model, bar.At(t), {look}, background).image;
  };
  MotionBlur blur;
  blur.samples = 7;
  blur.shutter = 0.8;
  std::vector<cv::Mat> renders;
  for (double t : blur.SampleTimes(5)) renders.push_back(render(t));
  const cv::Mat blurred = AverageImages(renders);
  ASSERT_EQ(blurred.type(), CV_32FC3);
  ASSERT_EQ(blurred.size(), cv::Size(160, 120));
  double worst = 0;
  for (int y = 0; y < blurred.rows; ++y) {
    for (int x = 0; x < blurred.cols; ++x) {
      for (int c = 0; c < 3; ++c) {
        double mean = 0;
        for (const cv::Mat& r : renders) mean += r.at<cv::Vec3f>(y, x)[c];
        mean /= renders.size();
        worst = std::max(worst, std::fabs(blurred.at<cv::Vec3f>(y, x)[c] - mean));
      }
    }
  }
  EXPECT_LT(worst, 1e-4);

  // The bar's edges smear over the 0.8 cm it moves during the exposure
  // (1.6 px): more pixels are between background and bar than when sharp.
  const cv::Mat sharp = render(5);
  auto in_between = [](const cv::Mat& image) {
    int count = 0;
    for (int y = 0; y < image.rows; ++y) {
      const float g = image.at<cv::Vec3f>(y, 80)[1];
      if (g > 11 && g < 159) ++count;
    }
    return count;
  };
  EXPECT_GE(in_between(blurred), in_between(sharp) + 2);
  // Off, a frame is the sharp render, bit for bit.
  std::vector<cv::Mat> one;
  for (double t : MotionBlur{}.SampleTimes(5)) one.push_back(render(t));
  EXPECT_TRUE(Identical(AverageImages(one), sharp));
}

// ---- Background video ----

// vtest.avi is read once for the tests that only look at it.
const BackgroundVideo& Vtest() {
  static const BackgroundVideo video(kVtest, cv::Size(320, 240));
  return video;
}

double MeanAbsDifference(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a, b, cv::NORM_L1) / double(a.total() * a.channels());
}

TEST(BackgroundVideo, FramesAreTheRenderersBackgroundAndMoveOverTime) {
  const BackgroundVideo& video = Vtest();
  EXPECT_EQ(video.path(), kVtest);
  EXPECT_EQ(video.size(), cv::Size(320, 240));
  EXPECT_GT(video.frame_count(), 100);
  const cv::Mat first = video.Frame(0);
  ASSERT_EQ(first.type(), CV_32FC3);
  ASSERT_EQ(first.size(), cv::Size(320, 240));
  double lowest, highest;
  cv::minMaxLoc(first.reshape(1), &lowest, &highest);
  EXPECT_GE(lowest, 0);
  EXPECT_LE(highest, 255);
  EXPECT_GT(highest - lowest, 100) << "an image, not a blank";
  // People walk: frames apart differ, and more the further apart.
  const double near = MeanAbsDifference(first, video.Frame(2));
  const double far = MeanAbsDifference(first, video.Frame(60));
  EXPECT_GT(near, 0.05);
  EXPECT_GT(far, near);
  EXPECT_GT(far, 1.0);

  // Resized as Render resizes a still background: a frame of the video,
  // given to Render whole, shows exactly where no link is.
  cv::VideoCapture capture(kVtest, cv::CAP_FFMPEG);
  cv::Mat raw, resized, expected;
  ASSERT_TRUE(capture.read(raw));
  cv::resize(raw, resized, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
  resized.convertTo(expected, CV_32FC3);
  EXPECT_TRUE(Identical(first, expected));
  Camera camera;
  camera.width = 320;
  camera.height = 240;
  camera.fx = camera.fy = 300;
  camera.cx = 159.5;
  camera.cy = 119.5;
  Model model;
  Link link;
  link.name = "limb";
  link.joint = "j";
  link.length = 0.2;
  link.mesh = MakeTruncatedCone(0.2, 0.03, 0.03);
  model.links.push_back(link);
  const ModelPose pose{{Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.8))}};
  const RenderOutput out = Renderer(camera).Render(model, pose, {LinkAppearance{}}, first);
  int empty = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      if (out.coverage.at<float>(y, x) != 0) continue;
      ASSERT_EQ(out.image.at<cv::Vec3f>(y, x), first.at<cv::Vec3f>(y, x)) << x << "," << y;
      ++empty;
    }
  }
  EXPECT_GT(empty, 50000);
}

TEST(BackgroundVideo, AFrameIsTheSameWhateverWasReadBefore) {
  const BackgroundVideo& video = Vtest();
  const cv::Mat seven = video.Frame(7);
  for (int k = 8; k < 45; ++k) video.Frame(k);  // far enough that 7 is no longer kept
  EXPECT_TRUE(Identical(video.Frame(3), Vtest().Frame(3)));
  EXPECT_TRUE(Identical(video.Frame(7), seven));
  cv::Mat changed = video.Frame(7);
  changed.setTo(cv::Scalar::all(0));  // a copy: the next call is not affected
  EXPECT_TRUE(Identical(video.Frame(7), seven));
  // Another reader of the same file, read in another order, agrees.
  const BackgroundVideo other(kVtest, cv::Size(320, 240));
  EXPECT_EQ(other.frame_count(), video.frame_count());
  EXPECT_TRUE(Identical(other.Frame(40), video.Frame(40)));
  EXPECT_TRUE(Identical(other.Frame(7), seven));
}

TEST(BackgroundVideo, ThreadsReadingOutOfOrderGetTheSameFrames) {
  const BackgroundVideo sequential(kVtest, cv::Size(160, 120));
  const int frames = 48;
  std::vector<cv::Mat> expected;
  for (int k = 0; k < frames; ++k) expected.push_back(sequential.Frame(k));

  const BackgroundVideo shared(kVtest, cv::Size(160, 120));
  std::vector<cv::Mat> got(frames);
  std::atomic<int> next{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    // As GenerateSequence's workers take frames; every thread also
    // looks back at a frame a little behind, as a late worker would.
    threads.emplace_back([&, t] {
      for (int k = next++; k < frames; k = next++) {
        got[k] = shared.Frame(k);
        shared.Frame(std::max(0, k - 3 - t));
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (int k = 0; k < frames; ++k) EXPECT_TRUE(Identical(got[k], expected[k])) << k;
  // A rewind past what is kept, then forward again.
  EXPECT_TRUE(Identical(shared.Frame(1), expected[1]));
  EXPECT_TRUE(Identical(shared.Frame(30), expected[30]));
}

// Writes a clip whose frame k is a flat colour, so frames can be told apart.
cv::Scalar ClipColour(int k) { return cv::Scalar(20 + 30 * k, 120, 230 - 25 * k); }

fs::path WriteClip(const fs::path& dir, int frames) {
  const fs::path path = dir / "clip.avi";
  cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                         25, cv::Size(64, 48), /*isColor=*/true);
  EXPECT_TRUE(writer.isOpened()) << "cannot write " << path;
  for (int k = 0; k < frames; ++k) writer.write(cv::Mat(48, 64, CV_8UC3, ClipColour(k)));
  return path;
}

TEST(BackgroundVideo, AShortClipLoops) {
  const fs::path path = WriteClip(TestDir(), 6);
  const BackgroundVideo video(path.string(), cv::Size(32, 24));
  ASSERT_EQ(video.frame_count(), 6);
  std::vector<cv::Mat> first_pass;
  for (int k = 0; k < 6; ++k) {
    first_pass.push_back(video.Frame(k));
    ASSERT_EQ(first_pass[k].size(), cv::Size(32, 24));
    const cv::Scalar mean = cv::mean(first_pass[k]);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean[c], ClipColour(k)[c], 4) << k << " " << c;
  }
  for (int k = 6; k < 40; ++k) EXPECT_TRUE(Identical(video.Frame(k), first_pass[k % 6])) << k;
  EXPECT_TRUE(Identical(video.Frame(-1), first_pass[5]));
  EXPECT_TRUE(Identical(video.Frame(-13), first_pass[5]));
}

void ExpectErrorNaming(const std::string& path, const std::string& what) {
  try {
    BackgroundVideo video(path, cv::Size(64, 48));
    ADD_FAILURE() << "no error for " << path;
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(what), std::string::npos) << message;
  }
}

TEST(BackgroundVideo, AMissingOrUnreadableFileIsNamed) {
  const fs::path dir = TestDir();
  ExpectErrorNaming((dir / "missing.avi").string(), "no such file");
  ExpectErrorNaming(dir.string(), "no such file");  // a folder is not a video
  {
    std::ofstream out(dir / "notes.avi");
    out << "hello, this is not a video\n";
  }
  ExpectErrorNaming((dir / "notes.avi").string(), "cannot be opened as a video");
  std::ofstream(dir / "empty.avi").close();
  ExpectErrorNaming((dir / "empty.avi").string(), "cannot be opened as a video");
}

}  // namespace
}  // namespace mimic
