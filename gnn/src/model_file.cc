// Writing and validating reading of the JSON model file.
#include "gnn/model_file.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace gnn {
namespace {

using nlohmann::json;

json MatrixToJson(const Eigen::MatrixXf& matrix) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < matrix.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < matrix.cols(); ++c)
      row.push_back(static_cast<double>(matrix(r, c)));
    rows.push_back(std::move(row));
  }
  return rows;
}

json VectorToJson(const Eigen::VectorXf& vector) {
  json values = json::array();
  for (Eigen::Index i = 0; i < vector.size(); ++i) values.push_back(static_cast<double>(vector(i)));
  return values;
}

json MlpToJson(const MlpParameters<float>& mlp) {
  json layers = json::array();
  for (int i = 0; i < mlp.num_layers(); ++i) {
    layers.push_back(
        {{"weight", MatrixToJson(mlp.weights[i])}, {"bias", VectorToJson(mlp.biases[i])}});
  }
  return layers;
}

json TransformsToJson(const std::vector<FeatureTransform>& transforms) {
  json values = json::array();
  for (const FeatureTransform& t : transforms) {
    values.push_back({{"log10", t.log10}, {"mean", t.mean}, {"std", t.std}});
  }
  return values;
}

json NormsToJson(const Eigen::VectorXd& norms) {
  json values = json::array();
  for (Eigen::Index i = 0; i < norms.size(); ++i) values.push_back(norms(i));
  return values;
}

// Reads values out of a JSON document, throwing ModelFileError with the source and key path.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const std::string& key, const std::string& problem) const {
    throw ModelFileError(source_ + ": " + key + ": " + problem);
  }

  const json& Require(const json& object, const std::string& parent, const char* key) const {
    const std::string path = parent.empty() ? key : parent + "." + key;
    if (!object.is_object()) Fail(parent.empty() ? "<root>" : parent, "expected an object");
    const auto it = object.find(key);
    if (it == object.end()) Fail(path, "missing key");
    return *it;
  }

  int Int(const json& object, const std::string& parent, const char* key) const {
    const json& value = Require(object, parent, key);
    if (!value.is_number_integer())
      Fail(Path(parent, key), "expected an integer, found " + Show(value));
    const int64_t number = value.get<int64_t>();
    if (number < std::numeric_limits<int>::min() || number > std::numeric_limits<int>::max()) {
      Fail(Path(parent, key), "integer out of range: " + value.dump());
    }
    return static_cast<int>(number);
  }

  bool Bool(const json& object, const std::string& parent, const char* key) const {
    const json& value = Require(object, parent, key);
    if (!value.is_boolean())
      Fail(Path(parent, key), "expected true or false, found " + Show(value));
    return value.get<bool>();
  }

  std::string String(const json& object, const std::string& parent, const char* key) const {
    const json& value = Require(object, parent, key);
    if (!value.is_string()) Fail(Path(parent, key), "expected a string, found " + Show(value));
    return value.get<std::string>();
  }

  double Number(const json& value, const std::string& path) const {
    if (value.is_null()) {
      Fail(path, "expected a finite number, found null (how JSON writers store NaN/infinity)");
    }
    if (!value.is_number()) Fail(path, "expected a number, found " + Show(value));
    const double number = value.get<double>();
    if (!std::isfinite(number)) Fail(path, "expected a finite number, found " + value.dump());
    return number;
  }

  float Float(const json& value, const std::string& path) const {
    const double number = Number(value, path);
    if (std::abs(number) > std::numeric_limits<float>::max()) {
      Fail(path, "value " + value.dump() + " overflows float32");
    }
    return static_cast<float>(number);
  }

  Eigen::MatrixXf Matrix(const json& value, const std::string& path, int rows, int cols) const {
    if (!value.is_array()) Fail(path, "expected an array of rows, found " + Show(value));
    const int found_rows = static_cast<int>(value.size());
    const int found_cols =
        found_rows > 0 && value[0].is_array() ? static_cast<int>(value[0].size()) : 0;
    if (found_rows != rows || found_cols != cols) {
      Fail(path, "expected shape " + std::to_string(rows) + "x" + std::to_string(cols) +
                     ", found " + std::to_string(found_rows) + "x" + std::to_string(found_cols));
    }
    Eigen::MatrixXf matrix(rows, cols);
    for (int r = 0; r < rows; ++r) {
      const json& row = value[r];
      const std::string row_path = path + "[" + std::to_string(r) + "]";
      if (!row.is_array() || static_cast<int>(row.size()) != cols) {
        Fail(row_path,
             "expected a row of " + std::to_string(cols) + " numbers, found " + Show(row));
      }
      for (int c = 0; c < cols; ++c) {
        matrix(r, c) = Float(row[c], row_path + "[" + std::to_string(c) + "]");
      }
    }
    return matrix;
  }

  Eigen::VectorXd Vector(const json& value, const std::string& path, int size) const {
    if (!value.is_array()) Fail(path, "expected an array, found " + Show(value));
    if (static_cast<int>(value.size()) != size) {
      Fail(path,
           "expected shape " + std::to_string(size) + ", found " + std::to_string(value.size()));
    }
    Eigen::VectorXd vector(size);
    for (int i = 0; i < size; ++i)
      vector(i) = Number(value[i], path + "[" + std::to_string(i) + "]");
    return vector;
  }

  Eigen::VectorXf FloatVector(const json& value, const std::string& path, int size) const {
    if (!value.is_array()) Fail(path, "expected an array, found " + Show(value));
    if (static_cast<int>(value.size()) != size) {
      Fail(path,
           "expected shape " + std::to_string(size) + ", found " + std::to_string(value.size()));
    }
    Eigen::VectorXf vector(size);
    for (int i = 0; i < size; ++i)
      vector(i) = Float(value[i], path + "[" + std::to_string(i) + "]");
    return vector;
  }

  MlpParameters<float> Mlp(const json& weights, const char* key, const std::string& parent,
                           const std::vector<int>& sizes) const {
    const std::string path = Path(parent, key);
    const json& layers = Require(weights, parent, key);
    const int num_layers = static_cast<int>(sizes.size()) - 1;
    if (!layers.is_array()) Fail(path, "expected an array of layers, found " + Show(layers));
    if (static_cast<int>(layers.size()) != num_layers) {
      Fail(path, "expected " + std::to_string(num_layers) + " layers, found " +
                     std::to_string(layers.size()));
    }
    MlpParameters<float> mlp;
    for (int i = 0; i < num_layers; ++i) {
      const std::string layer_path = path + "[" + std::to_string(i) + "]";
      mlp.weights.push_back(Matrix(Require(layers[i], layer_path, "weight"), layer_path + ".weight",
                                   sizes[i + 1], sizes[i]));
      mlp.biases.push_back(
          FloatVector(Require(layers[i], layer_path, "bias"), layer_path + ".bias", sizes[i + 1]));
    }
    return mlp;
  }

  std::vector<FeatureTransform> Transforms(const json& normalizer, const char* key,
                                           int size) const {
    const std::string path = Path("normalizer", key);
    const json& values = Require(normalizer, "normalizer", key);
    if (!values.is_array()) Fail(path, "expected an array, found " + Show(values));
    if (static_cast<int>(values.size()) != size) {
      Fail(path,
           "expected " + std::to_string(size) + " entries, found " + std::to_string(values.size()));
    }
    std::vector<FeatureTransform> transforms(size);
    for (int f = 0; f < size; ++f) {
      const std::string entry = path + "[" + std::to_string(f) + "]";
      transforms[f].log10 = Bool(values[f], entry, "log10");
      transforms[f].mean = Number(Require(values[f], entry, "mean"), entry + ".mean");
      transforms[f].std = Number(Require(values[f], entry, "std"), entry + ".std");
      if (!(transforms[f].std > 0.0))
        Fail(entry + ".std", "expected > 0, found " + std::to_string(transforms[f].std));
    }
    return transforms;
  }

  static std::string Path(const std::string& parent, const char* key) {
    return parent.empty() ? std::string(key) : parent + "." + key;
  }

  static std::string Show(const json& value) {
    std::string text = value.is_array() ? "an array of " + std::to_string(value.size()) + " entries"
                       : value.is_object() ? "an object"
                                           : value.dump();
    return text;
  }

 private:
  std::string source_;
};

}  // namespace

json ModelToJson(const GraphNetwork& network) {
  const GraphNetworkConfig& c = network.config();
  const GraphNetworkParameters<float>& p = network.parameters();
  const Normalizer& n = network.normalizer();
  json blocks = json::array();
  for (const BlockParameters<float>& block : p.blocks) {
    blocks.push_back(
        {{"edge_mlp", MlpToJson(block.edge_mlp)}, {"node_mlp", MlpToJson(block.node_mlp)}});
  }
  json model;
  model["format"] = kModelFormatName;
  model["format_version"] = kModelFormatVersion;
  model["architecture"] = {
      {"node_input_size", c.node_input_size},
      {"edge_input_size", c.edge_input_size},
      {"node_output_size", c.node_output_size},
      {"edge_output_size", c.edge_output_size},
      {"latent_size", c.latent_size},
      {"hidden_width", c.hidden_width},
      {"num_mlp_layers", c.num_mlp_layers},
      {"num_blocks", c.num_blocks},
      {"hidden_activation", ActivationName(c.hidden_activation)},
      {"latent_activation", ActivationName(c.latent_activation)},
      {"output_activation", ActivationName(c.output_activation)},
      {"aggregation", AggregationName(c.aggregation)},
      {"residual", c.residual},
  };
  model["normalizer"] = {
      {"node_inputs", TransformsToJson(n.node_inputs)},
      {"edge_inputs", TransformsToJson(n.edge_inputs)},
      {"node_output_norms", NormsToJson(n.node_output_norms)},
      {"edge_output_norms", NormsToJson(n.edge_output_norms)},
  };
  model["weights"] = {
      {"node_encoder", MlpToJson(p.node_encoder)},
      {"edge_encoder", MlpToJson(p.edge_encoder)},
      {"blocks", blocks},
      {"node_decoder", MlpToJson(p.node_decoder)},
      {"edge_decoder", MlpToJson(p.edge_decoder)},
  };
  model["metadata"] = network.metadata();
  return model;
}

GraphNetwork ModelFromJson(const json& model, const std::string& source) {
  const Reader reader(source);
  if (!model.is_object())
    reader.Fail("<root>", "expected a JSON object, found " + Reader::Show(model));
  const std::string format = reader.String(model, "", "format");
  if (format != kModelFormatName) {
    reader.Fail("format",
                std::string("expected \"") + kModelFormatName + "\", found \"" + format + "\"");
  }
  const int version = reader.Int(model, "", "format_version");
  if (version != kModelFormatVersion) {
    reader.Fail("format_version", "expected " + std::to_string(kModelFormatVersion) + ", found " +
                                      std::to_string(version));
  }
  const json& a = reader.Require(model, "", "architecture");
  GraphNetworkConfig config;
  config.node_input_size = reader.Int(a, "architecture", "node_input_size");
  config.edge_input_size = reader.Int(a, "architecture", "edge_input_size");
  config.node_output_size = reader.Int(a, "architecture", "node_output_size");
  config.edge_output_size = reader.Int(a, "architecture", "edge_output_size");
  config.latent_size = reader.Int(a, "architecture", "latent_size");
  config.hidden_width = reader.Int(a, "architecture", "hidden_width");
  config.num_mlp_layers = reader.Int(a, "architecture", "num_mlp_layers");
  config.num_blocks = reader.Int(a, "architecture", "num_blocks");
  auto activation = [&](const char* key) {
    const std::string name = reader.String(a, "architecture", key);
    const std::optional<Activation> parsed = ParseActivation(name);
    if (!parsed) {
      reader.Fail(Reader::Path("architecture", key),
                  "unknown activation \"" + name + "\" (allowed: identity, relu, tanh, sigmoid)");
    }
    return *parsed;
  };
  config.hidden_activation = activation("hidden_activation");
  config.latent_activation = activation("latent_activation");
  config.output_activation = activation("output_activation");
  const std::string aggregation = reader.String(a, "architecture", "aggregation");
  if (!ParseAggregation(aggregation)) {
    reader.Fail("architecture.aggregation",
                "unknown aggregation \"" + aggregation + "\" (allowed: sum, mean)");
  }
  config.aggregation = *ParseAggregation(aggregation);
  config.residual = reader.Bool(a, "architecture", "residual");
  std::string error;
  if (!config.IsValid(&error)) throw ModelFileError(source + ": " + error);

  const json& nj = reader.Require(model, "", "normalizer");
  Normalizer normalizer;
  normalizer.node_inputs = reader.Transforms(nj, "node_inputs", config.node_input_size);
  normalizer.edge_inputs = reader.Transforms(nj, "edge_inputs", config.edge_input_size);
  normalizer.node_output_norms =
      reader.Vector(reader.Require(nj, "normalizer", "node_output_norms"),
                    "normalizer.node_output_norms", config.node_output_size);
  normalizer.edge_output_norms =
      reader.Vector(reader.Require(nj, "normalizer", "edge_output_norms"),
                    "normalizer.edge_output_norms", config.edge_output_size);

  const json& w = reader.Require(model, "", "weights");
  const int l = config.latent_size;
  GraphNetworkParameters<float> parameters;
  parameters.node_encoder =
      reader.Mlp(w, "node_encoder", "weights", MlpLayerSizes(config, config.node_input_size, l));
  parameters.edge_encoder =
      reader.Mlp(w, "edge_encoder", "weights", MlpLayerSizes(config, config.edge_input_size, l));
  const json& blocks = reader.Require(w, "weights", "blocks");
  if (!blocks.is_array() || static_cast<int>(blocks.size()) != config.num_blocks) {
    reader.Fail("weights.blocks", "expected an array of " + std::to_string(config.num_blocks) +
                                      " blocks (architecture.num_blocks), found " +
                                      Reader::Show(blocks));
  }
  for (int k = 0; k < config.num_blocks; ++k) {
    const std::string path = "weights.blocks[" + std::to_string(k) + "]";
    BlockParameters<float> block;
    block.edge_mlp = reader.Mlp(blocks[k], "edge_mlp", path, MlpLayerSizes(config, 3 * l, l));
    block.node_mlp = reader.Mlp(blocks[k], "node_mlp", path, MlpLayerSizes(config, 2 * l, l));
    parameters.blocks.push_back(std::move(block));
  }
  const std::vector<int> no_layers(1, l);
  parameters.node_decoder = reader.Mlp(
      w, "node_decoder", "weights",
      config.node_output_size > 0 ? MlpLayerSizes(config, l, config.node_output_size) : no_layers);
  parameters.edge_decoder = reader.Mlp(
      w, "edge_decoder", "weights",
      config.edge_output_size > 0 ? MlpLayerSizes(config, l, config.edge_output_size) : no_layers);

  json metadata = json::object();
  if (const auto it = model.find("metadata"); it != model.end()) {
    if (!it->is_object()) reader.Fail("metadata", "expected an object, found " + Reader::Show(*it));
    metadata = *it;
  }
  if (!GraphNetwork::CheckConsistency(config, parameters, normalizer, &error)) {
    throw ModelFileError(source + ": " + error);
  }
  return GraphNetwork(config, parameters, normalizer, std::move(metadata));
}

GraphNetwork ParseModel(const std::string& text, const std::string& source) {
  json model;
  try {
    model = json::parse(text);
  } catch (const json::parse_error& e) {
    throw ModelFileError(source + ": not valid JSON (truncated or corrupted file?): " + e.what());
  }
  return ModelFromJson(model, source);
}

GraphNetwork LoadModel(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw ModelFileError(path + ": cannot open the file for reading");
  std::ostringstream text;
  text << file.rdbuf();
  if (file.bad()) throw ModelFileError(path + ": read error");
  return ParseModel(text.str(), path);
}

void SaveModel(const GraphNetwork& network, const std::string& path) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) throw ModelFileError(path + ": cannot open the file for writing");
  file << ModelToJson(network).dump(1) << "\n";
  file.flush();
  if (!file) throw ModelFileError(path + ": write error");
}

bool TryLoadModel(const std::string& path, std::optional<GraphNetwork>* network,
                  std::string* error) {
  try {
    network->emplace(LoadModel(path));
    return true;
  } catch (const ModelFileError& e) {
    if (error != nullptr) *error = e.what();
    return false;
  }
}

bool TrySaveModel(const GraphNetwork& network, const std::string& path, std::string* error) {
  try {
    SaveModel(network, path);
    return true;
  } catch (const ModelFileError& e) {
    if (error != nullptr) *error = e.what();
    return false;
  }
}

}  // namespace gnn
