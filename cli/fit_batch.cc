#include "fit_batch.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <mutex>
#include <sstream>
#include <system_error>
#include <utility>

#include "commands.h"
#include "file_util.h"
#include "fit_output.h"
#include "fit_varying.h"
#include "phongfit/core/error.h"
#include "phongfit/core/material_io.h"
#include "phongfit/fit/fit_scene.h"
#include "progress.h"
#include "util/format.h"
#include "util/parallel.h"

namespace phongfit {
namespace fs = std::filesystem;

namespace {

bool EndsWith(const std::string& text, std::string_view suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char ch : text) quoted += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return quoted + "\"";
}

// One scene, as `phongfit fit scene.json -o output` does it, without printing.
SceneOutcome FitOneScene(const fs::path& scene_path, const fs::path& output,
                         const FitOptions& options, const BatchConfig& config) {
  SceneOutcome outcome;
  outcome.scene = scene_path;
  outcome.output = output;
  try {
    if (config.vary) {
      VaryingFitConfig varying;
      varying.scene = scene_path.string();
      varying.output = output.string();
      varying.model = config.model;
      varying.options = options;
      varying.vary = *config.vary;
      varying.map_size = config.map_size;
      varying.progress = false;  // the batch's bar, not one per scene's views
      varying.flags = config.output.flags;
      varying.exports = config.output.exports;
      varying.export_options = config.output.export_options;
      const WrittenVaryingFit written = FitAndWriteVarying(varying);
      outcome.warnings = written.export_warnings;
      outcome.exit_code = written.exit_code;
      outcome.message = written.message;
      outcome.fit = SummaryOf(written.fit.result);
      return outcome;
    }
    Scene scene = ReadScene(scene_path);
    // One bar for the whole batch (Progress below), none per CSV read.
    SceneFitInputs inputs = ReadSceneFitInputs(&scene, "", output.string(), /*quiet=*/true,
                                               config.model, options.num_threads);
    CheckExportPaths(output, config.output);
    const SceneFit fit = FitScene(scene, std::move(inputs.data), config.model, options);
    const WrittenFit written =
        WriteSceneFit(fit, scene, output, config.output, scene_path.string());
    outcome.warnings = written.export_warnings;
    outcome.exit_code = written.exit_code;
    outcome.message = written.message;
    outcome.fit = fit.result;
  } catch (const InputError& e) {
    outcome.exit_code = kExitBadInput;
    outcome.message = ToFlags(e.what(), *config.output.flags);
  } catch (const std::bad_alloc&) {
    outcome.exit_code = kExitBadInput;  // as main() says it for one scene
    outcome.message = "out of memory: the scene is too large for the memory available";
  } catch (const std::exception& e) {
    outcome.exit_code = kExitInternal;
    outcome.message = std::string("internal error: ") + e.what();
  }
  return outcome;
}

// A one-line bar on standard error, redrawn as scenes finish; messages are printed above it.
class Progress {
 public:
  Progress(size_t total, bool enabled, bool quiet)
      : total_(total),
        json_(GetProgressStyle() == ProgressStyle::kJsonLines),
        enabled_(enabled && !json_),
        quiet_(quiet) {}

  void Finished(const SceneOutcome& outcome) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++done_;
    Clear();
    if (!quiet_) {
      for (const std::string& line : outcome.warnings) std::fprintf(stderr, "%s\n", line.c_str());
    }
    if (outcome.exit_code != kExitOk) {
      ++failed_;
      // Errors are printed even with --quiet: that flag keeps only errors. Most messages name
      // the scene's file already.
      const std::string scene = outcome.scene.string();
      const bool named = outcome.message.compare(0, scene.size(), scene) == 0;
      std::fprintf(stderr, "phongfit: %s%s%s\n",
                   outcome.exit_code == kExitBadInput ? "error: " : "",
                   named ? "" : (scene + ": ").c_str(), outcome.message.c_str());
    }
    if (json_ && !quiet_) {
      std::fprintf(stderr, "%s\n",
                   FormatProgressJson("fitting scenes", done_, total_, ProgressUnit::kScenes,
                                      done_ == total_)
                       .c_str());
    }
    Draw();
  }

  void Start() {
    std::lock_guard<std::mutex> lock(mutex_);
    Draw();
  }

  void Done() {
    std::lock_guard<std::mutex> lock(mutex_);
    Clear();
  }

 private:
  void Clear() {
    if (enabled_) std::fputs("\r\033[K", stderr);
  }
  void Draw() {
    if (!enabled_) return;
    constexpr size_t kWidth = 30;
    const size_t filled = total_ == 0 ? kWidth : kWidth * done_ / total_;
    std::fprintf(stderr, "\r[%s%s] %zu/%zu scenes", std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, '.').c_str(), done_, total_);
    if (failed_ > 0) std::fprintf(stderr, ", %zu failed", failed_);
    std::fflush(stderr);
  }

  std::mutex mutex_;
  size_t total_;
  bool json_;  // --log-json: a JSON line a finished scene, no bar
  bool enabled_;
  bool quiet_;
  size_t done_ = 0;
  size_t failed_ = 0;
};

void PrintTable(const std::vector<SceneOutcome>& outcomes) {
  size_t width = 5;
  for (const SceneOutcome& o : outcomes) width = std::max(width, o.scene.string().size());
  const int w = static_cast<int>(width);
  std::fprintf(stderr, "%-*s %-14s %8s %5s %12s %12s %8s\n", w, "scene", "status", "samples",
               "iter", "rmse", "shininess", "seconds");
  for (const SceneOutcome& o : outcomes) {
    const std::string status(StatusName(o.exit_code));
    if (o.fit) {
      std::fprintf(stderr, "%-*s %-14s %8zu %5d %12.6g %12.6g %8.3f\n", w, o.scene.string().c_str(),
                   status.c_str(), o.fit->samples, o.fit->iterations, o.fit->rmse,
                   o.fit->material.shininess, o.fit->seconds);
    } else {
      std::fprintf(stderr, "%-*s %-14s %8s %5s %12s %12s %8s\n", w, o.scene.string().c_str(),
                   status.c_str(), "-", "-", "-", "-", "-");
    }
  }
}

}  // namespace

std::vector<fs::path> ExpandSceneInputs(const std::vector<std::string>& inputs) {
  std::vector<fs::path> scenes;
  std::vector<std::string> errors;
  for (const std::string& input : inputs) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      std::vector<fs::path> found;
      for (const fs::directory_entry& entry : fs::directory_iterator(input, ec)) {
        const std::string name = entry.path().filename().string();
        if (entry.is_regular_file(ec) && EndsWith(name, ".json") &&
            !EndsWith(name, ".material.json")) {
          found.push_back(entry.path());
        }
      }
      if (ec) {
        errors.push_back(input + ": cannot list the folder: " + ec.message());
      } else if (found.empty()) {
        errors.push_back(input + ": the folder holds no scene (*.json but *.material.json)");
      }
      std::sort(found.begin(), found.end());
      scenes.insert(scenes.end(), found.begin(), found.end());
    } else if (fs::is_regular_file(input, ec)) {
      scenes.emplace_back(input);
    } else {
      errors.push_back(input + ": no such scene file or folder");
    }
  }
  if (!errors.empty()) throw InputError(JoinErrors(errors));
  return scenes;
}

fs::path BatchOutputPath(const fs::path& output_dir, const fs::path& scene) {
  return output_dir / (scene.stem().string() + ".material.json");
}

std::string_view StatusName(int exit_code) {
  switch (exit_code) {
    case kExitOk:
      return "ok";
    case kExitFitUnusable:
      return "unusable";
    case kExitBadInput:
      return "bad input";
    default:
      return "internal error";
  }
}

std::string SummaryCsv(const std::vector<SceneOutcome>& outcomes) {
  std::ostringstream out;
  out << "scene,output,status,exit_code,samples,dropped,iterations,seconds,rmse,cost,converged,"
         "model,ka_r,ka_g,ka_b,kd_r,kd_g,kd_b,ks_r,ks_g,ks_b,shininess,attenuation_constant,"
         "attenuation_linear,attenuation_quadratic,message\n";
  for (const SceneOutcome& o : outcomes) {
    out << CsvField(o.scene.string()) << "," << CsvField(o.output.string()) << ","
        << StatusName(o.exit_code) << "," << o.exit_code << ",";
    if (o.fit) {
      const FitResult& f = *o.fit;
      const Material& m = f.material;
      out << f.samples << "," << f.dropped << "," << f.iterations << ","
          << FormatShortest(f.seconds) << "," << FormatShortest(f.rmse) << ","
          << FormatShortest(f.cost) << "," << (f.converged ? "true" : "false") << ","
          << ToString(m.model);
      for (const Rgb* rgb : {&m.ka, &m.kd, &m.ks}) {
        for (int c = 0; c < 3; ++c) out << "," << FormatShortest((*rgb)[c]);
      }
      out << "," << FormatShortest(m.shininess) << "," << FormatShortest(m.attenuation.constant)
          << "," << FormatShortest(m.attenuation.linear) << ","
          << FormatShortest(m.attenuation.quadratic);
    } else {
      out << std::string(20, ',');  // 21 empty fields, samples … attenuation_quadratic
    }
    out << "," << CsvField(o.message) << "\n";
  }
  return out.str();
}

int RunFitBatch(const BatchConfig& config, const FitOptions& options) {
  const std::vector<fs::path> scenes = ExpandSceneInputs(config.inputs);

  // Every problem with the outputs at once, before any fit runs.
  std::vector<fs::path> outputs;
  std::vector<std::string> errors;
  std::map<fs::path, fs::path> first_scene_of;
  for (const fs::path& scene : scenes) NoteInput(scene);
  for (const fs::path& scene : scenes) {
    outputs.push_back(BatchOutputPath(config.output_dir, scene));
    const auto [it, inserted] = first_scene_of.emplace(outputs.back(), scene);
    if (!inserted) {
      errors.push_back(scene.string() + " and " + it->second.string() + " would both write " +
                       outputs.back().string() + " (scene names must differ)");
    }
    try {
      CheckNotAnInput(outputs.back());
    } catch (const InputError& e) {
      errors.push_back(e.what());
    }
  }
  if (!config.summary.empty()) {
    try {
      CheckNotAnInput(config.summary);
    } catch (const InputError& e) {
      errors.push_back(std::string("--summary: ") + e.what());
    }
  }
  if (!errors.empty()) throw InputError(JoinErrors(errors));
  std::error_code ec;
  fs::create_directories(config.output_dir, ec);
  if (ec) {
    throw InputError("--output-dir " + config.output_dir.string() +
                     ": cannot create: " + ec.message());
  }

  // Scenes across threads, the rest of the budget inside each fit (see the file comment).
  const int budget = ResolveThreadCount(options.num_threads);
  const int jobs = std::max(
      1, std::min(config.jobs > 0 ? config.jobs : budget, static_cast<int>(scenes.size())));
  FitOptions per_fit = options;
  per_fit.num_threads = std::max(1, budget / jobs);

  std::vector<SceneOutcome> outcomes(scenes.size());
  Progress progress(scenes.size(), config.progress, config.quiet);
  progress.Start();
  // FitOneScene throws nothing: a scene's failure is its outcome.
  ParallelFor(scenes.size(), jobs, [&](size_t i) {
    outcomes[i] = FitOneScene(scenes[i], outputs[i], per_fit, config);
    progress.Finished(outcomes[i]);
  });
  progress.Done();

  int exit_code = kExitOk;
  size_t failed = 0;
  for (const SceneOutcome& o : outcomes) {
    exit_code = std::max(exit_code, o.exit_code);  // the codes are ordered by severity
    failed += o.exit_code != kExitOk;
  }
  if (!config.summary.empty()) {
    const std::string csv = SummaryCsv(outcomes);
    WriteFileAtomically(config.summary, [&](std::ostream& out) { out << csv; });
  }
  if (!config.quiet) {
    PrintTable(outcomes);
    std::fprintf(stderr, "%zu scenes, %zu failed (%d fitted at once, %d threads per fit)\n",
                 scenes.size(), failed, jobs, per_fit.num_threads);
  }
  return exit_code;
}

}  // namespace phongfit
