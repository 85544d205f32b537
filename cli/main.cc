// phongfit: the command line, a table of subcommands (see commands.h). User errors are InputError
// exceptions, caught once here and turned into a one-line message and kExitBadInput.
#include <glog/logging.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "cli_flags.h"
#include "commands.h"
#include "file_util.h"
#include "phongfit/core/error.h"
#include "progress.h"

#ifndef PHONGFIT_VERSION
#define PHONGFIT_VERSION "0.0.0"
#endif

namespace phongfit {
namespace {

int Main(int argc, char** argv) {
  CLI::App app{"phongfit: recover Phong / Blinn-Phong material parameters from reflectance"};
  app.set_version_flag("--version", std::string("phongfit ") + PHONGFIT_VERSION);
  app.require_subcommand(1);
  const std::vector<Command> commands = {
      AddSynthCommand(app),   AddFitCommand(app),    AddRenderCommand(app), AddExportCommand(app),
      AddCompareCommand(app), AddImportCommand(app), AddCheckCommand(app),  AddGalleryCommand(app),
  };
  // --log-json on every command (and on import's own subcommands): where given, long work reports
  // its progress as JSON lines on standard error (src/progress.h), for scripts, in place of bars.
  std::function<void(CLI::App*)> add_log_json = [&](CLI::App* command) {
    command->add_flag_callback(
        "--log-json", [] { SetProgressStyle(ProgressStyle::kJsonLines); },
        "report progress as JSON lines on standard error (for scripts), not as bars");
    for (CLI::App* sub : command->get_subcommands([](CLI::App*) { return true; })) {
      add_log_json(sub);
    }
  };
  for (const Command& command : commands) add_log_json(command.app);
  // CLI11 would only say "A subcommand is required" for a misspelt one.
  if (argc > 1 && argv[1][0] != '-') {
    std::string known;
    bool found = false;
    for (const Command& command : commands) {
      known += (known.empty() ? "" : ", ") + command.app->get_name();
      found = found || command.app->get_name() == argv[1];
    }
    if (!found)
      throw InputError("unknown subcommand '" + std::string(argv[1]) + "' (known: " + known + ")");
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitBadInput;
  }
  for (const Command& command : commands) {
    if (!command.app->parsed()) continue;
    SetLibraryLogLevel(*command.app);
    try {
      return command.run();
    } catch (const InputError& e) {
      // The library names its option fields; the user gave flags (cli_flags.h).
      throw InputError(ToFlags(e.what(), *command.flags));
    }
  }
  return kExitBadInput;
}

}  // namespace
}  // namespace phongfit

int main(int argc, char** argv) {
  phongfit::RemoveTemporariesOnSignal();
  phongfit::GuardInputs();  // no output of the run replaces one of its inputs (file_util.h)
  // Ceres' own log lines (glog warnings such as "Residual and Jacobian evaluation failed") are for
  // Ceres' developers: every outcome of a fit is reported by phongfit itself, in its result and
  // its messages. Errors and fatal checks still print, and with a command's -q only fatal ones
  // (SetLibraryLogLevel, once the command line is parsed).
  FLAGS_minloglevel = google::GLOG_ERROR;
  try {
    return phongfit::Main(argc, argv);
  } catch (const phongfit::InputError& e) {
    std::fprintf(stderr, "phongfit: error: %s\n", e.what());
    return phongfit::kExitBadInput;
  } catch (const std::bad_alloc&) {
    // An input too large for this machine (the readers name the file where they can): bad input,
    // exit 2, like an image above --max-pixels.
    std::fprintf(stderr,
                 "phongfit: error: out of memory: the input is too large for the memory "
                 "available\n");
    return phongfit::kExitBadInput;
  } catch (const std::exception& e) {
    // OpenCV reports an allocation it could not make as its own exception (StsNoMem), which this
    // file does not see the type of: out of memory too, exit 2.
    if (std::strstr(e.what(), "Insufficient memory") != nullptr) {
      std::fprintf(stderr, "phongfit: error: out of memory: %s\n", e.what());
      return phongfit::kExitBadInput;
    }
    std::fprintf(stderr, "phongfit: internal error: %s\n", e.what());
    return phongfit::kExitInternal;
  }
}
