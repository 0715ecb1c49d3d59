#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "mimic/core/error.h"
#include "mimic/io/frame_source.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

// A fresh folder per test: ctest runs the tests of this file in parallel.
fs::path TestDir() {
  const fs::path dir = fs::path(MIMIC_TEST_TMP_DIR) / "frame_source" /
                       ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void WriteFile(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
  ASSERT_TRUE(out.good()) << path;
}

void WriteImage(const fs::path& path, const cv::Mat& image) {
  ASSERT_TRUE(cv::imwrite(path.string(), image)) << path;
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Frame k of a test sequence is uniformly grey at this level.
int Level(int k) { return 10 + 20 * k; }

cv::Mat Grey(int level) { return cv::Mat(12, 16, CV_8UC1, cv::Scalar(level)); }

cv::Mat RandomImage(int type) {
  cv::Mat image(24, 32, type);
  cv::randu(image, 0, 256);
  return image;
}

void MakeSequenceFolder(const fs::path& dir, int frames) {
  fs::create_directories(dir / "frames");
  WriteFile(dir / "camera.yaml",
            ReadFile(fs::path(MIMIC_DATA_DIR) / "cameras" / "seed_640x480.yaml"));
  for (int k = frames - 1; k >= 0; --k) {  // not in name order, in case listing follows creation
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", k);
    WriteImage(dir / "frames" / name, Grey(Level(k)));
  }
}

// Reads every frame, expecting each to be readable and uniformly at its level.
void ExpectLevels(FrameSource& source, const std::vector<std::string>& names,
                  const std::vector<int>& levels, int tolerance = 0) {
  ASSERT_EQ(names.size(), levels.size());
  Frame frame;
  std::string error;
  for (size_t k = 0; k < names.size(); ++k) {
    ASSERT_EQ(source.Next(&frame, &error), FrameStatus::kOk) << k << ": " << error;
    EXPECT_EQ(frame.index, static_cast<int>(k));
    EXPECT_DOUBLE_EQ(frame.timestamp, k / source.Fps());
    EXPECT_EQ(frame.name, names[k]);
    ASSERT_EQ(frame.grey.type(), CV_8UC1);
    ASSERT_EQ(frame.color.type(), CV_8UC3);
    EXPECT_EQ(frame.grey.size(), frame.color.size());
    double min = 0, max = 0;
    cv::minMaxLoc(frame.grey, &min, &max);
    EXPECT_NEAR(min, levels[k], tolerance) << names[k];
    EXPECT_NEAR(max, levels[k], tolerance) << names[k];
  }
  EXPECT_EQ(source.Next(&frame, &error), FrameStatus::kEnd);
}

void ExpectErrorNaming(const std::string& source, const std::string& what) {
  try {
    OpenFrameSource(source);
    ADD_FAILURE() << source << ": opened";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(source), std::string::npos) << message;
    EXPECT_NE(message.find(what), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

TEST(FrameSource, SequenceFolderTakesFpsFromSequenceYamlAndReadsFramesInOrder) {
  const fs::path dir = TestDir() / "seq";
  MakeSequenceFolder(dir, 5);
  WriteFile(dir / "sequence.yaml", "%YAML:1.0\n---\nname: test\nframes: 5\nfps: 25\n");
  ASSERT_TRUE(IsSequenceFolder(dir.string()));
  const auto source = OpenFrameSource(dir.string(), 30);
  EXPECT_EQ(source->Fps(), 25);
  EXPECT_EQ(source->FrameCount(), 5);
  EXPECT_NE(source->Description().find("sequence folder " + dir.string()), std::string::npos)
      << source->Description();
  ExpectLevels(*source, {"000000.png", "000001.png", "000002.png", "000003.png", "000004.png"},
               {Level(0), Level(1), Level(2), Level(3), Level(4)});
}

TEST(FrameSource, SequenceFolderWithoutFpsUsesTheGivenFps) {
  const fs::path dir = TestDir() / "seq";
  MakeSequenceFolder(dir, 2);  // as a recording: camera.yaml and frames/ only
  const auto source = OpenFrameSource(dir.string(), 12.5);
  EXPECT_EQ(source->Fps(), 12.5);
  ExpectLevels(*source, {"000000.png", "000001.png"}, {Level(0), Level(1)});
  // With a sequence.yaml that has no fps.
  WriteFile(dir / "sequence.yaml", "%YAML:1.0\n---\nname: test\n");
  EXPECT_EQ(OpenFrameSource(dir.string(), 12.5)->Fps(), 12.5);
}

TEST(FrameSource, BadFpsInSequenceYamlNamesFileAndField) {
  const fs::path dir = TestDir() / "seq";
  MakeSequenceFolder(dir, 1);
  for (const std::string fps : {"-3", "abc"}) {
    WriteFile(dir / "sequence.yaml", "%YAML:1.0\n---\nfps: " + fps + "\n");
    try {
      OpenFrameSource(dir.string());
      ADD_FAILURE() << "fps " << fps << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find((dir / "sequence.yaml").string() + ": fps"),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(FrameSource, SequenceFolderStatesItsExposureWhenSequenceYamlHasOne) {
  const fs::path dir = TestDir() / "seq";
  MakeSequenceFolder(dir, 1);
  EXPECT_TRUE(std::isnan(OpenFrameSource(dir.string())->Exposure()));  // no sequence.yaml
  WriteFile(dir / "sequence.yaml", "%YAML:1.0\n---\nfps: 30\n");
  EXPECT_TRUE(std::isnan(OpenFrameSource(dir.string())->Exposure()));
  WriteFile(dir / "sequence.yaml", "%YAML:1.0\n---\nfps: 30\nexposure: 0.5\n");
  EXPECT_EQ(OpenFrameSource(dir.string())->Exposure(), 0.5);
  for (const std::string exposure : {"-0.1", "1.5", "abc"}) {
    WriteFile(dir / "sequence.yaml", "%YAML:1.0\n---\nexposure: " + exposure + "\n");
    try {
      OpenFrameSource(dir.string());
      ADD_FAILURE() << "exposure " << exposure << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find((dir / "sequence.yaml").string() + ": exposure"),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(FrameSource, WithoutCameraYamlAFolderIsNoSequenceFolder) {
  const fs::path dir = TestDir();
  fs::create_directories(dir / "frames");
  WriteImage(dir / "frames" / "000000.png", Grey(1));
  EXPECT_FALSE(IsSequenceFolder(dir.string()));
  EXPECT_FALSE(IsSequenceFolder((dir / "missing").string()));
}

TEST(FrameSource, ImageFolderSortsByNameAndSkipsOtherFiles) {
  const fs::path dir = TestDir();
  WriteImage(dir / "f10.png", Grey(Level(2)));
  WriteImage(dir / "f2.png", Grey(Level(1)));
  WriteImage(dir / "f1.PNG", Grey(Level(0)));
  WriteImage(dir / "f11.png", Grey(Level(3)));
  WriteFile(dir / "notes.txt", "not a frame");
  WriteFile(dir / "f3.png.txt", "not a frame");
  WriteFile(dir / "._f1.png", "macOS metadata");
  fs::create_directories(dir / "f0.png");  // a folder, whatever its name
  const auto source = OpenFrameSource(dir.string(), 30);
  EXPECT_EQ(source->Fps(), 30);
  EXPECT_EQ(source->FrameCount(), 4);
  EXPECT_EQ(source->Description(), "image folder " + dir.string() + " (4 frames)");
  ExpectLevels(*source, {"f1.PNG", "f2.png", "f10.png", "f11.png"},
               {Level(0), Level(1), Level(2), Level(3)});
}

TEST(FrameSource, ImageFolderReadsEveryListedExtensionInAnyCase) {
  const fs::path dir = TestDir();
  const std::vector<std::string> names = {"0.png", "1.JPG", "2.jpeg", "3.Bmp",
                                          "4.pgm", "5.ppm", "6.tif",  "7.TIFF"};
  std::vector<int> levels;
  for (size_t k = 0; k < names.size(); ++k) {
    levels.push_back(Level(static_cast<int>(k)));
    cv::Mat image = Grey(levels.back());
    if (names[k] == "5.ppm") cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
    WriteImage(dir / names[k], image);
  }
  const auto source = OpenFrameSource(dir.string());
  EXPECT_EQ(source->FrameCount(), static_cast<int>(names.size()));
  ExpectLevels(*source, names, levels, /*tolerance=*/2);  // JPEG is lossy
}

TEST(FrameSource, PatternStartsAtZeroAndStopsAtTheFirstMissingIndex) {
  const fs::path dir = TestDir();
  for (int k : {0, 1, 2, 4}) {
    WriteImage(dir / ("img_" + std::to_string(k) + ".png"), Grey(Level(k)));
  }
  const std::string pattern = (dir / "img_%d.png").string();
  const auto source = OpenFrameSource(pattern, 10);
  EXPECT_EQ(source->FrameCount(), 3);
  EXPECT_EQ(source->Fps(), 10);
  EXPECT_NE(source->Description().find(pattern), std::string::npos) << source->Description();
  ExpectLevels(*source, {"img_0.png", "img_1.png", "img_2.png"}, {Level(0), Level(1), Level(2)});
}

TEST(FrameSource, PatternStartsAtOneWhenThereIsNoZero) {
  const fs::path dir = TestDir();
  for (int k = 1; k <= 3; ++k) {
    WriteImage(dir / ("00000" + std::to_string(k) + ".png"), Grey(Level(k)));
  }
  const auto source = OpenFrameSource((dir / "%06d.png").string());
  EXPECT_EQ(source->FrameCount(), 3);
  // Indices still count from 0: they number the frames delivered, not the files.
  ExpectLevels(*source, {"000001.png", "000002.png", "000003.png"}, {Level(1), Level(2), Level(3)});
}

TEST(FrameSource, PatternWithALiteralPercentAndRefusedPatterns) {
  const fs::path dir = TestDir();
  WriteImage(dir / "50%_0.png", Grey(7));
  const auto source = OpenFrameSource((dir / "50%%_%d.png").string());
  ExpectLevels(*source, {"50%_0.png"}, {7});
  // Anything but one integer field would be undefined behaviour in printf.
  for (const char* bad : {"%s.png", "%d_%d.png", "%-6d.png", "%ld.png", "x%"}) {
    ExpectErrorNaming((dir / bad).string(), "not a frame pattern");
  }
}

TEST(FrameSource, ColourFramesBecomeGreyLikeCvtColor) {
  const fs::path dir = TestDir();
  const cv::Mat original = RandomImage(CV_8UC3);
  WriteImage(dir / "colour.png", original);
  const auto source = OpenFrameSource(dir.string());
  Frame frame;
  ASSERT_EQ(source->Next(&frame), FrameStatus::kOk);
  cv::Mat expected_grey;
  cv::cvtColor(original, expected_grey, cv::COLOR_BGR2GRAY);
  ASSERT_EQ(frame.grey.type(), CV_8UC1);
  ASSERT_EQ(frame.color.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(frame.grey, expected_grey, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(frame.color, original, cv::NORM_INF), 0);
}

TEST(FrameSource, GreyFramesAreReplicatedIntoColour) {
  const fs::path dir = TestDir();
  const cv::Mat original = RandomImage(CV_8UC1);
  WriteImage(dir / "grey.png", original);
  const auto source = OpenFrameSource(dir.string());
  Frame frame;
  ASSERT_EQ(source->Next(&frame), FrameStatus::kOk);
  ASSERT_EQ(frame.grey.type(), CV_8UC1);
  ASSERT_EQ(frame.color.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(frame.grey, original, cv::NORM_INF), 0);
  std::vector<cv::Mat> channels;
  cv::split(frame.color, channels);
  for (const cv::Mat& channel : channels) EXPECT_EQ(cv::norm(channel, original, cv::NORM_INF), 0);
}

TEST(FrameSource, SixteenBitFramesAreScaledToEightBits) {
  const fs::path dir = TestDir();
  cv::Mat original(2, 3, CV_16UC1);
  const uint16_t values[] = {0, 257, 257 * 100, 257 * 200, 65535, 65535};
  std::copy(std::begin(values), std::end(values), original.begin<uint16_t>());
  WriteImage(dir / "deep.png", original);
  const auto source = OpenFrameSource(dir.string());
  Frame frame;
  ASSERT_EQ(source->Next(&frame), FrameStatus::kOk);
  ASSERT_EQ(frame.grey.type(), CV_8UC1);
  const cv::Mat expected = (cv::Mat_<uchar>(2, 3) << 0, 1, 100, 200, 255, 255);
  EXPECT_EQ(cv::norm(frame.grey, expected, cv::NORM_INF), 0) << frame.grey;
}

TEST(FrameSource, UndecodableFramesAreReportedAndSkipped) {
  const fs::path dir = TestDir();
  std::vector<uchar> png, jpeg;
  ASSERT_TRUE(cv::imencode(".png", RandomImage(CV_8UC1), png));
  ASSERT_TRUE(cv::imencode(".jpg", RandomImage(CV_8UC3), jpeg));
  WriteImage(dir / "000000.png", Grey(Level(0)));
  WriteFile(dir / "000001.png", "this is not a PNG file");
  WriteFile(dir / "000002.png", "");
  WriteFile(dir / "000003.png", std::string(png.begin(), png.begin() + png.size() / 2));
  // libjpeg decodes a cut JPEG without an error; the source must not.
  WriteFile(dir / "000004.jpg", std::string(jpeg.begin(), jpeg.begin() + jpeg.size() * 2 / 3));
  WriteFile(dir / "000005.jpg", std::string(jpeg.begin(), jpeg.end()));
  WriteImage(dir / "000006.png", Grey(Level(6)));
  const auto source = OpenFrameSource(dir.string(), 10);
  EXPECT_EQ(source->FrameCount(), 7);
  Frame frame;
  std::string error;
  ASSERT_EQ(source->Next(&frame, &error), FrameStatus::kOk);
  for (int k = 1; k <= 4; ++k) {
    const std::string name =
        (k == 4 ? "00000" + std::to_string(k) + ".jpg" : "00000" + std::to_string(k) + ".png");
    error.clear();
    ASSERT_EQ(source->Next(&frame, &error), FrameStatus::kUnreadable) << name;
    EXPECT_EQ(frame.index, k);
    EXPECT_EQ(frame.name, name);
    EXPECT_DOUBLE_EQ(frame.timestamp, k / 10.0);
    EXPECT_TRUE(frame.grey.empty());
    EXPECT_TRUE(frame.color.empty());
    EXPECT_NE(error.find(name), std::string::npos) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  }
  ASSERT_EQ(source->Next(&frame), FrameStatus::kOk);  // the whole JPEG, error not asked for
  EXPECT_EQ(frame.name, "000005.jpg");
  ASSERT_EQ(source->Next(&frame, &error), FrameStatus::kOk) << error;
  EXPECT_EQ(frame.index, 6);
  EXPECT_EQ(frame.name, "000006.png");
  EXPECT_EQ(frame.grey.at<uchar>(0, 0), Level(6));
  EXPECT_EQ(source->Next(&frame, &error), FrameStatus::kEnd);
}

// Bytes big-endian / little-endian, for headers written by hand.
std::string Big32(uint32_t v) { return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)}; }
std::string Little32(uint32_t v) { return {char(v), char(v >> 8), char(v >> 16), char(v >> 24)}; }
std::string Little16(uint32_t v) { return {char(v), char(v >> 8)}; }

// The decoder allocates a whole image from its header before reading a pixel (a 2.6 MB PNG
// of 30000 x 30000 black pixels: 24 s and 5.4 GB): a frame's size is read from its header
// first, and one no camera makes is an unreadable frame, named, never decoded.
TEST(FrameSource, FramesLargerThanAnyCameraAreRefusedFromTheirHeaders) {
  const fs::path dir = TestDir();
  const std::string junk(64, '\x55');
  const std::string png_header = std::string("\x89PNG\r\n\x1a\n", 8) + Big32(13) + "IHDR";
  const std::pair<std::string, std::string> frames[] = {
      {"000001.png", png_header + Big32(30000) + Big32(30000) + std::string("\x08\x02\0\0\0", 5)},
      {"000002.png", png_header + Big32(12000) + Big32(12000) + std::string("\x08\x00\0\0\0", 5)},
      {"000003.jpg", std::string("\xFF\xD8\xFF\xE0", 4) +
                         std::string("\x00\x10JFIF\0\x01\x01\0\0\x01\0\x01\0\0", 16) +
                         std::string("\xFF\xC0\x00\x11\x08", 5) +
                         std::string("\x4E\x20\x4E\x20", 4) + junk},
      {"000004.bmp", "BM" + Little32(0) + Little32(0) + Little32(54) + Little32(40) +
                         Little32(20000) + Little32(static_cast<uint32_t>(-20000)) + junk},
      {"000005.pgm", "P5\n# a comment\n20000 20000\n255\n" + junk},
      {"000006.tif", std::string("II*\0", 4) + Little32(8) + Little16(2) + Little16(256) +
                         Little16(4) + Little32(1) + Little32(20000) + Little16(257) + Little16(3) +
                         Little32(1) + Little32(20000) + junk},
  };
  const std::string expected[] = {
      "a PNG of 30000 x 30000 pixels, more than 16384 on a side",
      "a PNG of 12000 x 12000 pixels, more than 134217728 in all",
      "a JPEG of 20000 x 20000 pixels, more than 16384 on a side",
      "a BMP of 20000 x 20000 pixels, more than 16384 on a side",
      "a PNM of 20000 x 20000 pixels, more than 16384 on a side",
      "a TIFF of 20000 x 20000 pixels, more than 16384 on a side",
  };
  WriteImage(dir / "000000.png", Grey(Level(0)));
  for (const auto& [name, bytes] : frames) WriteFile(dir / name, bytes + junk);
  WriteImage(dir / "000007.png", Grey(Level(7)));
  const auto source = OpenFrameSource(dir.string(), 10);
  Frame frame;
  std::string error;
  ASSERT_EQ(source->Next(&frame, &error), FrameStatus::kOk);
  for (int k = 1; k <= 6; ++k) {
    SCOPED_TRACE(frames[k - 1].first);
    error.clear();
    ASSERT_EQ(source->Next(&frame, &error), FrameStatus::kUnreadable);
    EXPECT_EQ(error, (dir / frames[k - 1].first).string() + ": " + expected[k - 1]);
  }
  ASSERT_EQ(source->Next(&frame, &error), FrameStatus::kOk) << error;
  EXPECT_EQ(frame.grey.at<uchar>(0, 0), Level(7));

  // A video's frame size, from its stream before a frame is decoded.
  const fs::path wide = TestDir() / "wide.avi";
  {
    cv::VideoWriter writer(wide.string(), cv::CAP_FFMPEG,
                           cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(16400, 16));
    ASSERT_TRUE(writer.isOpened());
    writer.write(cv::Mat(16, 16400, CV_8UC3, cv::Scalar::all(128)));
  }
  ExpectErrorNaming(wide.string(), "its frames are 16400 x 16 pixels, more than 16384 on a side");
}

TEST(FrameSource, WholeJpegsOfEveryShapeAreReadAndCutOnesAreNot) {
  const fs::path dir = TestDir();
  auto bytes = [](const std::vector<uchar>& v) { return std::string(v.begin(), v.end()); };
  const cv::Mat image = RandomImage(CV_8UC3);
  std::vector<uchar> plain, progressive, restarts, thumbnail;
  ASSERT_TRUE(cv::imencode(".jpg", image, plain));
  ASSERT_TRUE(cv::imencode(".jpg", image, progressive, {cv::IMWRITE_JPEG_PROGRESSIVE, 1}));
  ASSERT_TRUE(cv::imencode(".jpg", image, restarts, {cv::IMWRITE_JPEG_RST_INTERVAL, 1}));
  ASSERT_TRUE(cv::imencode(".jpg", Grey(9), thumbnail));
  // A camera's EXIF thumbnail: a whole JPEG, end marker and all, in an APP1 segment before
  // the image's own data.
  const std::string app1 = std::string("Exif\0\0", 6) + bytes(thumbnail);
  const size_t length = app1.size() + 2;
  const std::string with_thumbnail =
      bytes(plain).substr(0, 2) + "\xFF\xE1" + static_cast<char>(length >> 8) +
      static_cast<char>(length & 0xFF) + app1 + bytes(plain).substr(2);
  // Bytes after the end marker, as "motion photos" append a video.
  const std::string trailing = bytes(plain) + std::string("\xFF\xDA\x00\x08more", 9);
  const std::vector<std::pair<std::string, std::string>> variants = {
      {"plain", bytes(plain)},
      {"progressive", bytes(progressive)},
      {"restarts", bytes(restarts)},
      {"thumbnail", with_thumbnail},
      {"trailing", trailing}};
  for (const auto& [name, data] : variants) {
    WriteFile(dir / ("whole_" + name + ".jpg"), data);
    WriteFile(dir / ("cut_" + name + ".jpg"), data.substr(0, data.size() * 2 / 3));
  }
  const auto source = OpenFrameSource(dir.string());
  EXPECT_EQ(source->FrameCount(), 10);
  Frame frame;
  std::string error;
  int whole = 0, cut = 0;
  for (FrameStatus status; (status = source->Next(&frame, &error)) != FrameStatus::kEnd;) {
    if (frame.name.rfind("whole_", 0) == 0) {
      EXPECT_EQ(status, FrameStatus::kOk) << error;
      EXPECT_EQ(frame.color.size(), image.size()) << frame.name;
      ++whole;
    } else {
      EXPECT_EQ(status, FrameStatus::kUnreadable) << frame.name;
      EXPECT_NE(error.find(frame.name), std::string::npos) << error;
      ++cut;
    }
  }
  EXPECT_EQ(whole, 5);
  EXPECT_EQ(cut, 5);
}

TEST(FrameSource, EndIsReturnedAgainAndLeavesTheFrameAlone) {
  const fs::path dir = TestDir();
  WriteImage(dir / "only.png", Grey(Level(3)));
  const auto source = OpenFrameSource(dir.string());
  Frame frame;
  ASSERT_EQ(source->Next(&frame), FrameStatus::kOk);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(source->Next(&frame), FrameStatus::kEnd);
  EXPECT_EQ(frame.name, "only.png");
  EXPECT_EQ(frame.grey.at<uchar>(0, 0), Level(3));
}

TEST(FrameSource, KeptFramesAreNotOverwrittenByTheNextOne) {
  const fs::path dir = TestDir();
  const cv::Mat colour0 = RandomImage(CV_8UC3), colour1 = RandomImage(CV_8UC3);
  WriteImage(dir / "0.png", colour0);
  WriteImage(dir / "1.png", colour1);
  WriteImage(dir / "2.png", Grey(1));
  WriteImage(dir / "3.png", Grey(2));
  const auto source = OpenFrameSource(dir.string());
  Frame frame;
  ASSERT_EQ(source->Next(&frame), FrameStatus::kOk);
  const cv::Mat grey0 = frame.grey, color0 = frame.color;  // shallow copies, as a tracker keeps
  ASSERT_EQ(source->Next(&frame), FrameStatus::kOk);
  ASSERT_EQ(source->Next(&frame), FrameStatus::kOk);
  const cv::Mat grey2 = frame.grey, color2 = frame.color;
  ASSERT_EQ(source->Next(&frame), FrameStatus::kOk);
  EXPECT_EQ(cv::norm(color0, colour0, cv::NORM_INF), 0);
  cv::Mat expected;
  cv::cvtColor(colour0, expected, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::norm(grey0, expected, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(grey2, Grey(1), cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(color2, cv::Mat(12, 16, CV_8UC3, cv::Scalar::all(1)), cv::NORM_INF), 0);
}

TEST(FrameSource, ErrorsNameTheSource) {
  const fs::path dir = TestDir();
  ExpectErrorNaming((dir / "missing").string(), "no such file or folder");
  ExpectErrorNaming((dir / "missing.avi").string(), "no such file or folder");
  fs::create_directories(dir / "empty");
  ExpectErrorNaming((dir / "empty").string(), "holds no images");
  fs::create_directories(dir / "text_only");
  WriteFile(dir / "text_only" / "readme.txt", "no frames here");
  ExpectErrorNaming((dir / "text_only").string(), "holds no images");
  fs::create_directories(dir / "seq" / "frames");  // a sequence folder whose frames/ is empty
  WriteFile(dir / "seq" / "camera.yaml", "%YAML:1.0\n");
  ExpectErrorNaming((dir / "seq").string(), "holds no images");
  WriteImage(dir / "000002.png", Grey(1));  // neither 0 nor 1
  ExpectErrorNaming((dir / "%06d.png").string(), "no first frame");
  ExpectErrorNaming((dir / "nowhere" / "%06d.png").string(), "no first frame");
  WriteFile(dir / "notes.txt", "hello, this is not a video\n");
  ExpectErrorNaming((dir / "notes.txt").string(), "cannot be opened as a video");
  WriteFile(dir / "empty.avi", "");
  ExpectErrorNaming((dir / "empty.avi").string(), "cannot be opened as a video");
  EXPECT_THROW(OpenFrameSource(""), Error);
  try {
    OpenFrameSource(dir.string() + "/000002.png", 0);
    ADD_FAILURE() << "fps 0 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fps"), std::string::npos) << e.what();
  }
}

TEST(FrameSource, VideoIsReadBackWithItsFrameCountAndFps) {
  const fs::path path = TestDir() / "clip.avi";
  const int frames = 10;
  const double fps = 12;
  auto colour = [](int k) { return cv::Scalar(20 + 20 * k, 120, 220 - 15 * k); };
  {
    cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG,
                           cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, cv::Size(64, 48),
                           /*isColor=*/true);
    // The FFmpeg backend of Debian's OpenCV writes MJPG; not being able to is a failure.
    ASSERT_TRUE(writer.isOpened()) << "cannot write " << path;
    for (int k = 0; k < frames; ++k) writer.write(cv::Mat(48, 64, CV_8UC3, colour(k)));
  }
  const auto source = OpenFrameSource(path.string(), 30);
  EXPECT_EQ(source->FrameCount(), frames);
  EXPECT_NEAR(source->Fps(), fps, 1e-6);
  EXPECT_NE(source->Description().find("video " + path.string()), std::string::npos)
      << source->Description();
  Frame frame;
  std::string error;
  cv::Mat first_grey, first_color;
  for (int k = 0; k < frames; ++k) {
    ASSERT_EQ(source->Next(&frame, &error), FrameStatus::kOk) << k << ": " << error;
    EXPECT_EQ(frame.index, k);
    EXPECT_DOUBLE_EQ(frame.timestamp, k / fps);
    EXPECT_EQ(frame.name, "frame " + std::to_string(k));
    ASSERT_EQ(frame.color.type(), CV_8UC3);
    ASSERT_EQ(frame.grey.type(), CV_8UC1);
    ASSERT_EQ(frame.color.size(), cv::Size(64, 48));
    ASSERT_EQ(frame.grey.size(), cv::Size(64, 48));
    const cv::Mat expected_color(48, 64, CV_8UC3, colour(k));
    cv::Mat expected_grey;
    cv::cvtColor(expected_color, expected_grey, cv::COLOR_BGR2GRAY);
    // MJPEG is lossy; a flat colour comes back within a few levels.
    EXPECT_LE(cv::norm(frame.color, expected_color, cv::NORM_INF), 6) << k;
    EXPECT_LE(cv::norm(frame.grey, expected_grey, cv::NORM_INF), 4) << k;
    if (k == 0) {
      first_grey = frame.grey;
      first_color = frame.color;
    }
  }
  for (int k = 0; k < 2; ++k) EXPECT_EQ(source->Next(&frame, &error), FrameStatus::kEnd);
  EXPECT_LE(cv::norm(first_color, cv::Mat(48, 64, CV_8UC3, colour(0)), cv::NORM_INF), 6);
}

}  // namespace
}  // namespace mimic
