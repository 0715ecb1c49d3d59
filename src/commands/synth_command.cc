// mimic-synth SCENARIO -o DIR: renders a synthetic scenario into a sequence
// folder with its ground truth, and prints the frame-to-frame displacement
// maxima it measured.
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "commands/command_line.h"
#include "mimic/commands/commands.h"
#include "mimic/core/data_files.h"
#include "mimic/core/error.h"
#include "mimic/synthetic/synthetic.h"

namespace mimic {
namespace {

constexpr char kUsage[] =
    "usage: mimic-synth SCENARIO -o DIR [--frames N] [--noise SIGMA] [--seed N] [--quiet]\n"
    "       mimic-synth SCENARIO --stats-only\n";
constexpr char kDescription[] =
    "  Renders SCENARIO (a scenario YAML file, or a bundled one by name: seed_arm,\n"
    "  wave_noisy, reach_hand) into the sequence folder DIR, with its ground truth.\n";
constexpr char kExitStatus[] =
    "Exit status: 0 done, 1 bad input or output, 2 bad command line, 130 interrupted\n"
    "(Ctrl-C, SIGTERM; the unfinished folder is removed).";

void PrintDisplacement(const std::vector<DisplacementStats>& displacement) {
  std::printf("largest frame-to-frame displacement:\n");
  std::printf("  %-12s %10s %10s\n", "joint", "3-D (cm)", "image (px)");
  for (const DisplacementStats& d : displacement) {
    std::printf("  %-12s %10.3f %10.3f\n", d.joint.c_str(), d.max_3d * 100, d.max_image);
  }
  std::printf("median and 95th percentile of the frame-to-frame displacement:\n");
  std::printf("  %-12s %10s %10s %10s %10s\n", "joint", "median cm", "p95 cm", "median px",
              "p95 px");
  for (const DisplacementStats& d : displacement) {
    std::printf("  %-12s %10.3f %10.3f %10.3f %10.3f\n", d.joint.c_str(), d.median_3d * 100,
                d.p95_3d * 100, d.median_image, d.p95_image);
  }
}

}  // namespace

int RunSynthCommand(int argc, char** argv) {
  commands::CommandLine line("mimic-synth", kUsage, kDescription, kExitStatus);
  CLI::App& app = line.app();
  std::string scenario_path, output_dir;
  int frames = -1, seed = -1;
  double noise = -1;
  bool quiet = false, stats_only = false;
  app.add_option("SCENARIO", scenario_path, "the scenario (above)")->type_name("");
  app.add_option("-o,--output", output_dir, "the sequence folder to write")->type_name("DIR");
  app.add_option("--frames", frames, "override the scenario's frame count")
      ->type_name("N")
      ->check(commands::IntegerAtLeast(1));
  app.add_option("--noise", noise, "override the image noise (grey levels, per channel)")
      ->type_name("SIGMA")
      ->check(commands::NumberIn(0, 255));
  app.add_option("--seed", seed, "override the noise seed")
      ->type_name("N")
      ->check(commands::IntegerAtLeast(0));
  app.add_flag("--stats-only", stats_only,
               "only print the displacement maxima of the trajectory (renders nothing)");
  app.add_flag("-q,--quiet", quiet, "print only errors");
  int exit_code = 0;
  if (!line.Parse(argc, argv, &exit_code)) return exit_code;
  if (scenario_path.empty()) return line.UsageError("no scenario given");
  if (output_dir.empty() && !stats_only) return line.UsageError("no output folder given (-o DIR)");
  scenario_path = ResolveDataFile(DataKind::kScenario, scenario_path);

  commands::CatchStopSignals();
  const std::atomic<bool>& stop = commands::StopRequested();
  try {
    Scenario scenario = LoadScenario(scenario_path);
    if (frames > 0) scenario.frames = frames;
    if (noise >= 0) scenario.noise_sigma = noise;
    if (seed >= 0) scenario.seed = static_cast<unsigned>(seed);
    if (stats_only) {
      PrintDisplacement(MeasureDisplacement(scenario.camera, ScenarioJointTrack(scenario)));
      return 0;
    }
    const GenerationReport report = GenerateSequence(scenario, output_dir, &stop);
    if (!quiet) {
      std::printf("mimic-synth: %s: %d frames of %dx%d in %.1f s -> %s\n", scenario.name.c_str(),
                  report.frames, scenario.camera.width, scenario.camera.height, report.seconds,
                  report.output_dir.c_str());
      PrintDisplacement(report.displacement);
    }
  } catch (const std::exception& e) {
    line.Error(e.what());
    return stop ? commands::kExitInterrupted : 1;
  }
  return 0;
}

}  // namespace mimic
