// Every shading model the tool knows, as descriptors (model_descriptor.h says what one holds), and
// the dispatch from a ShadingModel value to its descriptor type. Names in files and on the
// command line, rendering, synthesis and the fit all reach a model through here, so a new model
// is its descriptor's header, one entry in ShadingModels and one ShadingModel value.
#ifndef PHONGFIT_CORE_SHADING_MODELS_H_
#define PHONGFIT_CORE_SHADING_MODELS_H_

#include <tuple>
#include <type_traits>
#include <utility>

#include "phongfit/core/model_descriptor.h"
#include "phongfit/core/normalized_blinn_phong.h"

namespace phongfit {

using ShadingModels = std::tuple<BlinnPhongModel, PhongModel, NormalizedBlinnPhongModel>;

// f(Descriptor{}) for `model`'s descriptor; f returns the same type for every descriptor.
template <size_t I = 0, typename F>
auto VisitModel(ShadingModel model, F&& f) {
  using Model = std::tuple_element_t<I, ShadingModels>;
  if constexpr (I + 1 == std::tuple_size_v<ShadingModels>) {
    // The last descriptor: every other was ruled out (a value outside the enum, which no parser
    // produces, lands here too).
    return f(Model{});
  } else {
    if (Model::kModel == model) return f(Model{});
    return VisitModel<I + 1>(model, std::forward<F>(f));
  }
}

// f(Descriptor{}) for every descriptor, in ShadingModels order.
template <typename F>
void ForEachModel(F&& f) {
  std::apply([&](auto... model) { (f(model), ...); }, ShadingModels{});
}

}  // namespace phongfit

#endif  // PHONGFIT_CORE_SHADING_MODELS_H_
