// Where mimic's bundled data is (models, cameras, scenarios, textures,
// robots: the source tree's data/, installed as share/mimic), and short
// names for the files in it, so that an installed command needs no source
// tree: `mimic-robot --robot r2`, `mimic-synth seed_arm -o out/seed_arm`.
#pragma once

#include <string>

namespace mimic {

// The data folder, the first of: $MIMIC_DATA_DIR when set; share/mimic
// beside the running executable's bin/ (an installed or unpacked copy,
// wherever its prefix is); the data/ of the source tree this library was
// built from (build-tree commands); the configured install prefix's
// share/mimic (other programs linking the library). "" when none exists. An existing
// $MIMIC_DATA_DIR that is not a folder is not used.
std::string DataDirectory();

// What a command-line file argument names: an existing path as it is;
// otherwise a bundled file of that KIND by its short name (robot: "r2",
// "mini_arm"; model: "right_arm", "right_arm_hand"; camera:
// "seed_640x480"; scenario: "seed_arm", "wave_noisy", ...), when one
// exists; otherwise the argument unchanged, so that the loader's message
// names what the user typed.
enum class DataKind { kRobot, kModel, kCamera, kScenario };
std::string ResolveDataFile(DataKind kind, const std::string& name_or_path);

// "mimic 0.1.0 (data: FOLDER)", for --version.
std::string VersionLine();

}  // namespace mimic
