#include "commands/command_line.h"

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <utility>

#include "core/text_format.h"
#include "mimic/core/data_files.h"

namespace mimic::commands {
namespace {

// --help: the usage and what the command does first, then CLI11's option table.
class HelpFormatter : public CLI::Formatter {
 public:
  explicit HelpFormatter(std::string head) : head_(std::move(head)) {}
  std::string make_description(const CLI::App*) const override { return ""; }
  std::string make_usage(const CLI::App*, std::string) const override { return head_; }

 private:
  std::string head_;
};

std::atomic<bool> g_stop{false};

extern "C" void OnStopSignal(int signal_number) {
  g_stop = true;
  std::signal(signal_number, SIG_DFL);
}

// The whole of TEXT as a finite number.
bool WholeNumber(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return end != text.c_str() && *end == '\0' && std::isfinite(*value);
}

}  // namespace

CommandLine::CommandLine(std::string program, std::string usage, std::string description,
                         std::string exit_status)
    : program_(std::move(program)), usage_(std::move(usage)), app_("", program_) {
  app_.formatter(std::make_shared<HelpFormatter>(usage_ + description));
  app_.footer(exit_status);
  app_.set_version_flag("--version", VersionLine(), "the version and where the bundled data is");
}

bool CommandLine::Parse(int argc, char** argv, int* exit_code) {
  try {
    app_.parse(argc, argv);
    return true;
  } catch (const CLI::ExtrasError&) {
    // Said as the commands always said it: the first argument not taken.
    const std::string extra = app_.remaining().empty() ? "?" : app_.remaining().front();
    std::string positional;
    for (const CLI::Option* option : app_.get_options()) {
      if (option->get_positional()) positional = option->get_name();
    }
    if (!extra.empty() && extra[0] == '-') {
      *exit_code = UsageError("unknown option " + extra);
    } else if (!positional.empty()) {
      *exit_code = UsageError("more than one " + positional + " given (" + extra + ")");
    } else {
      *exit_code = UsageError("unexpected argument " + extra);
    }
    return false;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) {  // --help, --version: printed
      *exit_code = app_.exit(e);
      return false;
    }
    *exit_code = UsageError(e.what());
    return false;
  }
}

int CommandLine::UsageError(const std::string& message) const {
  std::fprintf(stderr, "%s: %s\n%s(--help lists the options)\n", program_.c_str(), message.c_str(),
               usage_.c_str());
  return kExitUsage;
}

void CommandLine::Error(const std::string& message) const {
  std::fprintf(stderr, "%s: error: %s\n", program_.c_str(), message.c_str());
}

CLI::Validator NumberIn(double min, double max, bool min_open) {
  const std::string range =
      std::string(min_open ? "(" : "[") + FormatNumber(min) + ", " + FormatNumber(max) + "]";
  return CLI::Validator(
      [=](std::string& text) {
        double value = 0;
        if (WholeNumber(text, &value) && (min_open ? value > min : value >= min) && value <= max) {
          return std::string();
        }
        return "needs a number in " + range + ", not '" + text + "'";
      },
      "");
}

CLI::Validator IntegerIn(int min, int max) {
  return CLI::Validator(
      [=](std::string& text) {
        double value = 0;
        if (WholeNumber(text, &value) && value == std::floor(value) && value >= min &&
            value <= max && text.find_first_of(".eE") == std::string::npos) {
          return std::string();
        }
        return "needs an integer in [" + std::to_string(min) + ", " + std::to_string(max) +
               "], not '" + text + "'";
      },
      "");
}

CLI::Validator IntegerAtLeast(int min) {
  return CLI::Validator(
      [=](std::string& text) {
        double value = 0;
        if (WholeNumber(text, &value) && value == std::floor(value) && value >= min &&
            value <= 2147483647.0 && text.find_first_of(".eE") == std::string::npos) {
          return std::string();
        }
        return "needs an integer >= " + std::to_string(min) + ", not '" + text + "'";
      },
      "");
}

bool ParseFrameSize(const std::string& text, int min, int max, int* width, int* height) {
  const size_t x = text.find('x');
  if (x == std::string::npos || x == 0 || x + 1 == text.size()) return false;
  int values[2] = {0, 0};
  const std::string parts[2] = {text.substr(0, x), text.substr(x + 1)};
  for (int i = 0; i < 2; ++i) {
    if (parts[i].size() > 5) return false;
    for (const char c : parts[i]) {
      if (c < '0' || c > '9') return false;
      values[i] = values[i] * 10 + (c - '0');
    }
    if (values[i] < min || values[i] > max) return false;
  }
  *width = values[0];
  *height = values[1];
  return true;
}

CLI::Validator FrameSize(int min, int max) {
  return CLI::Validator(
      [=](std::string& text) {
        int width = 0, height = 0;
        if (ParseFrameSize(text, min, max, &width, &height)) return std::string();
        return "needs WIDTHxHEIGHT, each in [" + std::to_string(min) + ", " + std::to_string(max) +
               "], e.g. 640x480, not '" + text + "'";
      },
      "");
}

std::atomic<bool>& StopRequested() { return g_stop; }

void CatchStopSignals() {
  g_stop = false;
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
}

}  // namespace mimic::commands
