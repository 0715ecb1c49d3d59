// What the commands share on their command lines (CLI11): the help layout
// (usage and description first, then CLI11's option table, then the exit
// status), --version, exit code 2 with the usage line for a bad command line,
// validators that check the whole text of a value, and the stop flag that
// SIGINT and SIGTERM set.
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <string>

namespace mimic::commands {

constexpr int kExitUsage = 2;
constexpr int kExitInterrupted = 130;

class CommandLine {
 public:
  // USAGE: the usage lines ("usage: PROGRAM ..."), DESCRIPTION what the
  // command does, EXIT_STATUS the meaning of its exit codes.
  CommandLine(std::string program, std::string usage, std::string description,
              std::string exit_status);

  CLI::App& app() { return app_; }
  const std::string& program() const { return program_; }

  // Parses ARGV. True when the command should run; otherwise *EXIT_CODE is
  // 0 (--help or --version printed) or 2 (the error printed with the usage).
  bool Parse(int argc, char** argv, int* exit_code);
  // A bad command line found after parsing (options that need or exclude
  // each other by value): prints MESSAGE with the usage; returns 2.
  int UsageError(const std::string& message) const;
  // "PROGRAM: error: MESSAGE" on stderr.
  void Error(const std::string& message) const;

 private:
  std::string program_, usage_;
  CLI::App app_;
};

// Values checked as a whole text: "3x", "nan" and "640x480junk" are refused.
CLI::Validator NumberIn(double min, double max, bool min_open = false);  // (or [) min, max]
CLI::Validator IntegerAtLeast(int min);
CLI::Validator IntegerIn(int min, int max);
// WIDTHxHEIGHT, digits only, each in [MIN, MAX].
CLI::Validator FrameSize(int min, int max);
bool ParseFrameSize(const std::string& text, int min, int max, int* width, int* height);

// Set by the first SIGINT or SIGTERM after CatchStopSignals (a clean stop at
// the next frame); a second one ends the process at once.
std::atomic<bool>& StopRequested();
void CatchStopSignals();

}  // namespace mimic::commands
