#include <pcl_wgicp/core/model.h>

#include "model_format.h"

#include <cmath>
#include <set>
#include <sstream>

namespace pcl_wgicp
{
namespace core
{

using format::kMaxDescriptionLength;
using format::validFeatureName;

ModelError::ModelError(const std::string& source,
                       const std::string& reason,
                       std::int64_t offset)
    : std::runtime_error("pcl_wgicp model '" + source + "': " + reason
                         + (offset >= 0
                                ? " (at byte offset " + std::to_string(offset) + ")"
                                : std::string())),
      source_(source), reason_(reason), offset_(offset)
{
}

void
validateModel(const Model& model, const std::string& source)
{
  const auto fail = [&](const std::string& why) { throw ModelError(source, why); };
  const std::string arch_error = model.architecture.validationError();
  if (!arch_error.empty())
    fail("invalid architecture: " + arch_error);
  const std::size_t d = static_cast<std::size_t>(model.architecture.input_dim);
  if (model.feature_names.size() != d)
    fail(std::to_string(model.feature_names.size()) + " feature names for "
         + std::to_string(d) + " inputs");
  std::set<std::string> seen;
  for (const auto& name : model.feature_names) {
    if (!validFeatureName(name))
      fail("feature name '" + name + "' is not 1-64 characters of [A-Za-z0-9_]");
    if (!seen.insert(name).second)
      fail("feature '" + name + "' appears twice");
  }
  if (static_cast<std::size_t>(model.feature_mean.size()) != d
      || static_cast<std::size_t>(model.feature_std.size()) != d)
    fail("standardisation statistics do not have one mean and std per input");
  for (std::size_t i = 0; i < d; ++i) {
    if (!format::fitsFloat(model.feature_mean(i)))
      fail("mean of feature '" + model.feature_names[i] + "' is not finite in float");
    if (!format::validStd(model.feature_std(i)))
      fail("std of feature '" + model.feature_names[i]
           + "' is not in [FLT_MIN, FLT_MAX]");
  }
  if (model.parameters.size() != model.architecture.numParameters())
    fail(std::to_string(model.parameters.size()) + " parameters, the architecture has "
         + std::to_string(model.architecture.numParameters()));
  for (Eigen::Index k = 0; k < model.parameters.size(); ++k)
    if (!format::fitsFloat(model.parameters(k)))
      fail("a parameter is NaN, infinite or beyond float range");
  if (model.description.size() > kMaxDescriptionLength)
    fail("description longer than 1 MiB");
}

} // namespace core
} // namespace pcl_wgicp
