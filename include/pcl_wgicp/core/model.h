/**
 * A weight-network model in memory: architecture, input features with their
 * standardisation, parameters and description; its validation, its error type, and
 * the conversions to and from a WeightNetwork. model_io.h reads and writes it.
 */
#pragma once

#include <pcl_wgicp/core/weight_network.h>

#include <Eigen/Core>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief A model file that cannot be read or written, with where and why. */
class ModelError : public std::runtime_error
{
public:
  /** \brief Offset value meaning "not about a particular byte". */
  static constexpr std::int64_t kNoOffset = -1;

  /** \param[in] source the file path (or "<memory>")
   * \param[in] reason what is wrong, in words
   * \param[in] offset byte offset in the file the problem was found at, or kNoOffset
   */
  ModelError(const std::string& source,
             const std::string& reason,
             std::int64_t offset = kNoOffset);

  /** \brief The file path or buffer name. */
  const std::string& source() const
  {
    return source_;
  }

  /** \brief What is wrong, without the file name and offset. */
  const std::string& reason() const
  {
    return reason_;
  }

  /** \brief Byte offset of the problem, or kNoOffset. */
  std::int64_t offset() const
  {
    return offset_;
  }

private:
  std::string source_;
  std::string reason_;
  std::int64_t offset_;
};

/** \brief A weight-network model: everything a model file holds, in double. */
struct Model {
  /** \brief Layer sizes and activation slope. */
  NetworkArchitecture architecture;
  /** \brief Names of the input features, in input order (see point_features.h). */
  std::vector<std::string> feature_names;
  /** \brief Standardisation: mean of each raw feature. */
  Eigen::VectorXd feature_mean;
  /** \brief Standardisation: standard deviation of each raw feature (> 0). */
  Eigen::VectorXd feature_std;
  /** \brief Flat parameters laid out as WeightNetwork::getParameters(). */
  Eigen::VectorXd parameters;
  /** \brief Free text: how and on what the model was trained. */
  std::string description;
};

/** \brief Throw ModelError (offset kNoOffset) unless the model is complete and
 * consistent: valid architecture, one name/mean/std per input, std > 0, the right
 * number of parameters, everything finite.
 * \param[in] model the model
 * \param[in] source name used in the error message
 */
void validateModel(const Model& model, const std::string& source);

/** \brief A network holding the model's parameters and standardisation. */
template <typename Scalar>
WeightNetwork<Scalar>
makeNetwork(const Model& model)
{
  validateModel(model, "<model>");
  WeightNetwork<Scalar> net(model.architecture);
  net.setParameters(model.parameters.template cast<Scalar>());
  net.setInputStandardization(model.feature_mean.template cast<Scalar>(),
                              model.feature_std.template cast<Scalar>());
  return net;
}

/** \brief A model of a network (parameters converted exactly to double).
 * \param[in] network the network
 * \param[in] feature_names names of its inputs, in order
 * \param[in] description free text stored with it
 */
template <typename Scalar>
Model
makeModel(const WeightNetwork<Scalar>& network,
          const std::vector<std::string>& feature_names,
          const std::string& description = "")
{
  Model model;
  model.architecture = network.getArchitecture();
  model.feature_names = feature_names;
  model.feature_mean = network.getInputMean().template cast<double>();
  model.feature_std = network.getInputStd().template cast<double>();
  model.parameters = network.getParameters().template cast<double>();
  model.description = description;
  validateModel(model, "<model>");
  return model;
}

} // namespace core
} // namespace pcl_wgicp
