// mimic-synth SCENARIO -o DIR: renders a synthetic scenario into a sequence
// folder with its ground truth, and prints the frame-to-frame displacement
// maxima it measured.
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "mimic/data_files.h"
#include "mimic/error.h"
#include "mimic/synthetic.h"

namespace {

// Set by SIGINT/SIGTERM: the generator stops at the next frame and removes
// its temporary folder, so an interrupted run leaves nothing behind.
std::atomic<bool> g_interrupted{false};
extern "C" void OnSignal(int) { g_interrupted = true; }

constexpr char kUsage[] =
    "usage: mimic-synth SCENARIO -o DIR [--frames N] [--noise SIGMA] [--seed N] [--quiet]\n"
    "       mimic-synth SCENARIO --stats-only\n"
    "  Renders SCENARIO (a scenario YAML file, or a bundled one by name: seed_arm,\n"
    "  wave_noisy, reach_hand) into the sequence folder DIR.\n"
    "  --frames N     override the scenario's frame count\n"
    "  --noise SIGMA  override the image noise (grey levels, per channel)\n"
    "  --seed N       override the noise seed\n"
    "  --quiet        print only errors\n"
    "  --stats-only   only print the displacement maxima of the trajectory (renders nothing)\n"
    "  --version      the version and where the bundled data is\n";

int UsageError(const std::string& message) {
  std::fprintf(stderr, "mimic-synth: %s\n%s", message.c_str(), kUsage);
  return 2;
}

bool ParseNumber(const char* text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text, &end);
  return end != text && *end == '\0' && std::isfinite(*value);
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario_path, output_dir;
  double frames = -1, noise = -1, seed = -1;
  bool quiet = false;
  bool stats_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](double* out) {
      if (i + 1 >= argc) return false;
      return ParseNumber(argv[++i], out);
    };
    if (arg == "-h" || arg == "--help") {
      std::printf("%s", kUsage);
      return 0;
    } else if (arg == "--version") {
      std::printf("%s\n", mimic::VersionLine().c_str());
      return 0;
    } else if (arg == "-o" || arg == "--output") {
      if (i + 1 >= argc) return UsageError("-o needs a folder");
      output_dir = argv[++i];
    } else if (arg == "--frames") {
      if (!value(&frames) || frames < 1 || frames != static_cast<int>(frames)) {
        return UsageError("--frames needs a positive integer");
      }
    } else if (arg == "--noise") {
      if (!value(&noise) || noise < 0) return UsageError("--noise needs a number >= 0");
    } else if (arg == "--seed") {
      if (!value(&seed) || seed < 0 || seed != static_cast<unsigned>(seed)) {
        return UsageError("--seed needs an integer >= 0");
      }
    } else if (arg == "--stats-only") {
      stats_only = true;
    } else if (arg == "--quiet" || arg == "-q") {
      quiet = true;
    } else if (!arg.empty() && arg[0] == '-') {
      return UsageError("unknown option " + arg);
    } else if (scenario_path.empty()) {
      scenario_path = arg;
    } else {
      return UsageError("more than one scenario given");
    }
  }
  if (scenario_path.empty()) return UsageError("no scenario given");
  if (output_dir.empty() && !stats_only) return UsageError("no output folder given (-o DIR)");
  scenario_path = mimic::ResolveDataFile(mimic::DataKind::kScenario, scenario_path);

  try {
    mimic::Scenario scenario = mimic::LoadScenario(scenario_path);
    if (frames > 0) scenario.frames = static_cast<int>(frames);
    if (noise >= 0) scenario.noise_sigma = noise;
    if (seed >= 0) scenario.seed = static_cast<unsigned>(seed);
    std::vector<mimic::DisplacementStats> displacement;
    if (stats_only) {
      displacement =
          mimic::MeasureDisplacement(scenario.camera, mimic::ScenarioJointTrack(scenario));
    } else {
      std::signal(SIGINT, OnSignal);
      std::signal(SIGTERM, OnSignal);
      const mimic::GenerationReport report =
          mimic::GenerateSequence(scenario, output_dir, &g_interrupted);
      displacement = report.displacement;
      if (!quiet) {
        std::printf("mimic-synth: %s: %d frames of %dx%d in %.1f s -> %s\n", scenario.name.c_str(),
                    report.frames, scenario.camera.width, scenario.camera.height, report.seconds,
                    report.output_dir.c_str());
      }
    }
    if (!quiet || stats_only) {
      std::printf("largest frame-to-frame displacement:\n");
      std::printf("  %-12s %10s %10s\n", "joint", "3-D (cm)", "image (px)");
      for (const mimic::DisplacementStats& d : displacement) {
        std::printf("  %-12s %10.3f %10.3f\n", d.joint.c_str(), d.max_3d * 100, d.max_image);
      }
    }
  } catch (const mimic::Error& e) {
    std::fprintf(stderr, "mimic-synth: error: %s\n", e.what());
    return g_interrupted ? 130 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mimic-synth: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
