// The data a command fits or compares: a scene's samples CSV, its images, or both.
#include <cstdio>

#include "commands.h"
#include "error.h"
#include "file_util.h"

namespace phongfit {

FitData BuildSceneFitData(Scene* scene, const std::string& samples_override, ShadingModel model,
                          const std::string& output, int num_threads,
                          std::optional<ImageLoadStats>* image_stats, size_t* csv_rows,
                          bool quiet) {
  const bool csv = !samples_override.empty() || scene->samples.has_value();
  if (!csv && !scene->images) {
    throw InputError(scene->file.string() +
                     ": the scene names neither samples nor images (give --samples)");
  }
  FitData data;
  data.model = model;
  if (csv) {
    const SampleSet samples = ReadSceneSamples(scene, samples_override, quiet);
    if (csv_rows != nullptr) *csv_rows = samples.size();
    CheckNotSameFile(output, *scene->samples);
    data = BuildFitData(*scene, samples, model);
  }
  if (scene->images) {
    for (const ImageView& view : scene->images->views) CheckNotSameFile(output, view.file);
    ImageLoadOptions options;
    options.num_threads = num_threads;
    const ImageSamples images = LoadImageSamples(*scene, options);
    // The image rows see the camera as their viewer (images.scene), the CSV rows the scene's.
    const FitData image_data = BuildFitData(images.scene, images.samples, model);
    if (csv) {
      data.Append(image_data);
    } else {
      data = image_data;
    }
    *image_stats = images.stats;
  }
  return data;
}

}  // namespace phongfit
