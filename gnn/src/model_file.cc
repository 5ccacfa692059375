// Writing and validating reading of the JSON model file.
#include "gnn/model_file.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include "internal/check.h"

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

// Records why a model file cannot be read or written.
bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

// True if `text` is well-formed UTF-8 (RFC 3629: shortest forms only, no surrogates, at most
// U+10FFFF), the strings JSON text may hold.
bool IsValidUtf8(const std::string& text) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t size = text.size();
  for (std::size_t i = 0; i < size;) {
    const unsigned char lead = bytes[i];
    int num_continuation = 0;
    unsigned char min_second = 0x80, max_second = 0xBF;  // the allowed range of the second byte
    if (lead < 0x80) {
      ++i;
      continue;
    } else if (lead >= 0xC2 && lead <= 0xDF) {
      num_continuation = 1;
    } else if (lead >= 0xE0 && lead <= 0xEF) {
      num_continuation = 2;
      if (lead == 0xE0) min_second = 0xA0;  // no overlong forms
      if (lead == 0xED) max_second = 0x9F;  // no surrogates
    } else if (lead >= 0xF0 && lead <= 0xF4) {
      num_continuation = 3;
      if (lead == 0xF0) min_second = 0x90;  // no overlong forms
      if (lead == 0xF4) max_second = 0x8F;  // nothing above U+10FFFF
    } else {
      return false;
    }
    if (size - i <= static_cast<std::size_t>(num_continuation)) return false;
    if (bytes[i + 1] < min_second || bytes[i + 1] > max_second) return false;
    for (int k = 2; k <= num_continuation; ++k) {
      if (bytes[i + k] < 0x80 || bytes[i + k] > 0xBF) return false;
    }
    i += num_continuation + 1;
  }
  return true;
}

// Finds the first string or key in `value` that is not UTF-8 (JSON text must be UTF-8, and a
// document built in code may hold any bytes). Sets *key to its path and *problem to what is
// wrong, and returns false; true if every string is UTF-8.
bool CheckUtf8(const json& value, const std::string& path, std::string* key,
               std::string* problem) {
  if (value.is_string()) {
    if (IsValidUtf8(value.get_ref<const std::string&>())) return true;
    *key = path;
    *problem = "invalid UTF-8 in a string (JSON text must be UTF-8)";
    return false;
  }
  if (value.is_object()) {
    for (const auto& [name, item] : value.items()) {
      if (!IsValidUtf8(name)) {
        *key = path;
        *problem = "invalid UTF-8 in a key (JSON text must be UTF-8)";
        return false;
      }
      if (!CheckUtf8(item, path + "." + name, key, problem)) return false;
    }
  } else if (value.is_array()) {
    for (std::size_t i = 0; i < value.size(); ++i) {
      if (!CheckUtf8(value[i], path + "[" + std::to_string(i) + "]", key, problem)) return false;
    }
  }
  return true;
}

// Collects the message of the first syntax error, for text that json::parse(text, nullptr,
// false) discarded: the same message json::parse would throw, without the exception.
class ParseErrorCollector : public nlohmann::json_sax<json> {
 public:
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return true; }
  bool key(string_t&) override { return true; }
  bool end_object() override { return true; }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t, const std::string&, const json::exception& exception) override {
    message = exception.what();
    return false;
  }

  std::string message = "unknown parse error";
};

// Reads values out of a JSON document. Every method returns false after writing
// "<source>: <key>: <problem>" into *error, and writes its output only on success.
class Reader {
 public:
  Reader(std::string source, std::string* error) : source_(std::move(source)), error_(error) {}

  bool Fail(const std::string& key, const std::string& problem) const {
    return gnn::Fail(error_, source_ + ": " + key + ": " + problem);
  }

  bool Require(const json& object, const std::string& parent, const char* key,
               const json** value) const {
    if (!object.is_object()) return Fail(parent.empty() ? "<root>" : parent, "expected an object");
    const auto it = object.find(key);
    if (it == object.end()) return Fail(Path(parent, key), "missing key");
    *value = &*it;
    return true;
  }

  bool Int(const json& object, const std::string& parent, const char* key, int* result) const {
    const json* value = nullptr;
    if (!Require(object, parent, key, &value)) return false;
    if (!value->is_number_integer()) {
      return Fail(Path(parent, key), "expected an integer, found " + Show(*value));
    }
    // An integer above the int64 range is stored unsigned; get<int64_t> would wrap it.
    const bool too_large = value->is_number_unsigned() &&
                           value->get<uint64_t>() > static_cast<uint64_t>(
                                                        std::numeric_limits<int>::max());
    const int64_t number = too_large ? 0 : value->get<int64_t>();
    if (too_large || number < std::numeric_limits<int>::min() ||
        number > std::numeric_limits<int>::max()) {
      return Fail(Path(parent, key), "integer out of range: " + value->dump());
    }
    *result = static_cast<int>(number);
    return true;
  }

  bool Bool(const json& object, const std::string& parent, const char* key, bool* result) const {
    const json* value = nullptr;
    if (!Require(object, parent, key, &value)) return false;
    if (!value->is_boolean()) {
      return Fail(Path(parent, key), "expected true or false, found " + Show(*value));
    }
    *result = value->get<bool>();
    return true;
  }

  bool String(const json& object, const std::string& parent, const char* key,
              std::string* result) const {
    const json* value = nullptr;
    if (!Require(object, parent, key, &value)) return false;
    if (!value->is_string()) {
      return Fail(Path(parent, key), "expected a string, found " + Show(*value));
    }
    *result = value->get<std::string>();
    return true;
  }

  bool Number(const json& value, const std::string& path, double* result) const {
    if (value.is_null()) {
      return Fail(path,
                  "expected a finite number, found null (how JSON writers store NaN/infinity)");
    }
    if (!value.is_number()) return Fail(path, "expected a number, found " + Show(value));
    const double number = value.get<double>();
    if (!std::isfinite(number)) {
      return Fail(path, "expected a finite number, found " + value.dump());
    }
    *result = number;
    return true;
  }

  bool Float(const json& value, const std::string& path, float* result) const {
    double number = 0.0;
    if (!Number(value, path, &number)) return false;
    if (std::abs(number) > std::numeric_limits<float>::max()) {
      return Fail(path, "value " + value.dump() + " overflows float32");
    }
    *result = static_cast<float>(number);
    return true;
  }

  bool Matrix(const json& value, const std::string& path, int rows, int cols,
              Eigen::MatrixXf* result) const {
    if (!value.is_array()) return Fail(path, "expected an array of rows, found " + Show(value));
    const int found_rows = static_cast<int>(value.size());
    const int found_cols =
        found_rows > 0 && value[0].is_array() ? static_cast<int>(value[0].size()) : 0;
    if (found_rows != rows || found_cols != cols) {
      return Fail(path, "expected shape " + std::to_string(rows) + "x" + std::to_string(cols) +
                            ", found " + std::to_string(found_rows) + "x" +
                            std::to_string(found_cols));
    }
    Eigen::MatrixXf matrix(rows, cols);
    for (int r = 0; r < rows; ++r) {
      const json& row = value[r];
      const std::string row_path = path + "[" + std::to_string(r) + "]";
      if (!row.is_array() || static_cast<int>(row.size()) != cols) {
        return Fail(row_path,
                    "expected a row of " + std::to_string(cols) + " numbers, found " + Show(row));
      }
      for (int c = 0; c < cols; ++c) {
        if (!Float(row[c], row_path + "[" + std::to_string(c) + "]", &matrix(r, c))) return false;
      }
    }
    *result = std::move(matrix);
    return true;
  }

  bool Vector(const json& value, const std::string& path, int size,
              Eigen::VectorXd* result) const {
    if (!CheckArrayShape(value, path, size)) return false;
    Eigen::VectorXd vector(size);
    for (int i = 0; i < size; ++i) {
      if (!Number(value[i], path + "[" + std::to_string(i) + "]", &vector(i))) return false;
    }
    *result = std::move(vector);
    return true;
  }

  bool FloatVector(const json& value, const std::string& path, int size,
                   Eigen::VectorXf* result) const {
    if (!CheckArrayShape(value, path, size)) return false;
    Eigen::VectorXf vector(size);
    for (int i = 0; i < size; ++i) {
      if (!Float(value[i], path + "[" + std::to_string(i) + "]", &vector(i))) return false;
    }
    *result = std::move(vector);
    return true;
  }

  bool Mlp(const json& weights, const char* key, const std::string& parent,
           const std::vector<int>& sizes, MlpParameters<float>* result) const {
    const std::string path = Path(parent, key);
    const json* layers = nullptr;
    if (!Require(weights, parent, key, &layers)) return false;
    const int num_layers = static_cast<int>(sizes.size()) - 1;
    if (!layers->is_array()) {
      return Fail(path, "expected an array of layers, found " + Show(*layers));
    }
    if (static_cast<int>(layers->size()) != num_layers) {
      return Fail(path, "expected " + std::to_string(num_layers) + " layers, found " +
                            std::to_string(layers->size()));
    }
    MlpParameters<float> mlp;
    mlp.weights.resize(num_layers);
    mlp.biases.resize(num_layers);
    for (int i = 0; i < num_layers; ++i) {
      const std::string layer_path = path + "[" + std::to_string(i) + "]";
      const json* weight = nullptr;
      const json* bias = nullptr;
      if (!Require((*layers)[i], layer_path, "weight", &weight) ||
          !Matrix(*weight, layer_path + ".weight", sizes[i + 1], sizes[i], &mlp.weights[i]) ||
          !Require((*layers)[i], layer_path, "bias", &bias) ||
          !FloatVector(*bias, layer_path + ".bias", sizes[i + 1], &mlp.biases[i])) {
        return false;
      }
    }
    *result = std::move(mlp);
    return true;
  }

  bool Transforms(const json& normalizer, const char* key, int size,
                  std::vector<FeatureTransform>* result) const {
    const std::string path = Path("normalizer", key);
    const json* values = nullptr;
    if (!Require(normalizer, "normalizer", key, &values)) return false;
    if (!values->is_array()) return Fail(path, "expected an array, found " + Show(*values));
    if (static_cast<int>(values->size()) != size) {
      return Fail(path, "expected " + std::to_string(size) + " entries, found " +
                            std::to_string(values->size()));
    }
    std::vector<FeatureTransform> transforms(size);
    for (int f = 0; f < size; ++f) {
      const json& value = (*values)[f];
      const std::string entry = path + "[" + std::to_string(f) + "]";
      const json* mean = nullptr;
      const json* deviation = nullptr;
      if (!Bool(value, entry, "log10", &transforms[f].log10) ||
          !Require(value, entry, "mean", &mean) ||
          !Number(*mean, entry + ".mean", &transforms[f].mean) ||
          !Require(value, entry, "std", &deviation) ||
          !Number(*deviation, entry + ".std", &transforms[f].std)) {
        return false;
      }
      if (!(transforms[f].std > 0.0)) {
        return Fail(entry + ".std", "expected > 0, found " + std::to_string(transforms[f].std));
      }
    }
    *result = std::move(transforms);
    return true;
  }

  static std::string Path(const std::string& parent, const char* key) {
    return parent.empty() ? std::string(key) : parent + "." + key;
  }

  // A short description of `value` for messages. Strings that are not UTF-8 (possible in a
  // document built in code) are shown with replacement characters instead of making dump throw.
  static std::string Show(const json& value) {
    if (value.is_array()) return "an array of " + std::to_string(value.size()) + " entries";
    if (value.is_object()) return "an object";
    return value.dump(-1, ' ', false, json::error_handler_t::replace);
  }

 private:
  bool CheckArrayShape(const json& value, const std::string& path, int size) const {
    if (!value.is_array()) return Fail(path, "expected an array, found " + Show(value));
    if (static_cast<int>(value.size()) != size) {
      return Fail(path, "expected shape " + std::to_string(size) + ", found " +
                            std::to_string(value.size()));
    }
    return true;
  }

  std::string source_;
  std::string* error_;
};

json BlocksToJson(const std::vector<BlockParameters<float>>& blocks) {
  json values = json::array();
  for (const BlockParameters<float>& block : blocks) {
    values.push_back(
        {{"edge_mlp", MlpToJson(block.edge_mlp)}, {"node_mlp", MlpToJson(block.node_mlp)}});
  }
  return values;
}

}  // namespace

json ModelToJson(const GraphNetwork& network) {
  const GraphNetworkConfig& c = network.config();
  const GraphNetworkParameters<float>& p = network.parameters();
  const Normalizer& n = network.normalizer();
  json model;
  model["format"] = kModelFormatName;
  model["format_version"] =
      c.is_multilevel() ? kModelFormatVersion : kSingleLevelModelFormatVersion;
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
  if (c.is_multilevel()) {
    model["architecture"]["max_num_levels"] = c.max_num_levels;
    model["architecture"]["min_coarse_nodes"] = c.min_coarse_nodes;
    model["architecture"]["num_level_blocks"] = c.num_level_blocks;
  }
  model["normalizer"] = {
      {"node_inputs", TransformsToJson(n.node_inputs)},
      {"edge_inputs", TransformsToJson(n.edge_inputs)},
      {"node_output_norms", NormsToJson(n.node_output_norms)},
      {"edge_output_norms", NormsToJson(n.edge_output_norms)},
  };
  model["weights"] = {
      {"node_encoder", MlpToJson(p.node_encoder)},
      {"edge_encoder", MlpToJson(p.edge_encoder)},
      {"blocks", BlocksToJson(p.blocks)},
      {"node_decoder", MlpToJson(p.node_decoder)},
      {"edge_decoder", MlpToJson(p.edge_decoder)},
  };
  if (c.is_multilevel()) {
    model["weights"]["coarse_blocks"] = BlocksToJson(p.coarse_blocks);
    model["weights"]["prolongation"] = MlpToJson(p.prolongation);
    model["weights"]["up_blocks"] = BlocksToJson(p.up_blocks);
  }
  model["metadata"] = network.metadata();
  return model;
}

bool ModelFromJson(const json& model, const std::string& source,
                   std::optional<GraphNetwork>* network, std::string* error) {
  const Reader reader(source, error);
  if (!model.is_object()) {
    return reader.Fail("<root>", "expected a JSON object, found " + Reader::Show(model));
  }
  std::string format;
  if (!reader.String(model, "", "format", &format)) return false;
  if (format != kModelFormatName) {
    return reader.Fail("format", std::string("expected \"") + kModelFormatName + "\", found \"" +
                                     format + "\"");
  }
  int version = 0;
  if (!reader.Int(model, "", "format_version", &version)) return false;
  if (version != kSingleLevelModelFormatVersion && version != kModelFormatVersion) {
    return reader.Fail("format_version",
                       "expected " + std::to_string(kSingleLevelModelFormatVersion) + " or " +
                           std::to_string(kModelFormatVersion) + ", found " +
                           std::to_string(version));
  }
  const json* a = nullptr;
  if (!reader.Require(model, "", "architecture", &a)) return false;
  GraphNetworkConfig config;
  for (const auto& [key, field] : {std::pair{"node_input_size", &config.node_input_size},
                                   std::pair{"edge_input_size", &config.edge_input_size},
                                   std::pair{"node_output_size", &config.node_output_size},
                                   std::pair{"edge_output_size", &config.edge_output_size},
                                   std::pair{"latent_size", &config.latent_size},
                                   std::pair{"hidden_width", &config.hidden_width},
                                   std::pair{"num_mlp_layers", &config.num_mlp_layers},
                                   std::pair{"num_blocks", &config.num_blocks}}) {
    if (!reader.Int(*a, "architecture", key, field)) return false;
  }
  for (const auto& [key, field] :
       {std::pair{"hidden_activation", &config.hidden_activation},
        std::pair{"latent_activation", &config.latent_activation},
        std::pair{"output_activation", &config.output_activation}}) {
    std::string name;
    if (!reader.String(*a, "architecture", key, &name)) return false;
    const std::optional<Activation> parsed = ParseActivation(name);
    if (!parsed) {
      return reader.Fail(Reader::Path("architecture", key),
                         "unknown activation \"" + name +
                             "\" (allowed: identity, relu, tanh, sigmoid)");
    }
    *field = *parsed;
  }
  std::string aggregation;
  if (!reader.String(*a, "architecture", "aggregation", &aggregation)) return false;
  const std::optional<Aggregation> parsed_aggregation = ParseAggregation(aggregation);
  if (!parsed_aggregation) {
    return reader.Fail("architecture.aggregation",
                       "unknown aggregation \"" + aggregation + "\" (allowed: sum, mean)");
  }
  config.aggregation = *parsed_aggregation;
  if (!reader.Bool(*a, "architecture", "residual", &config.residual)) return false;
  // Version 1 has no multilevel keys (the defaults: single-level); version 2 requires them.
  if (version >= 2) {
    for (const auto& [key, field] : {std::pair{"max_num_levels", &config.max_num_levels},
                                     std::pair{"min_coarse_nodes", &config.min_coarse_nodes},
                                     std::pair{"num_level_blocks", &config.num_level_blocks}}) {
      if (!reader.Int(*a, "architecture", key, field)) return false;
    }
  }
  std::string problem;
  if (!config.IsValid(&problem)) return Fail(error, source + ": " + problem);

  const json* nj = nullptr;
  const json* node_norms = nullptr;
  const json* edge_norms = nullptr;
  Normalizer normalizer;
  if (!reader.Require(model, "", "normalizer", &nj) ||
      !reader.Transforms(*nj, "node_inputs", config.node_input_size, &normalizer.node_inputs) ||
      !reader.Transforms(*nj, "edge_inputs", config.edge_input_size, &normalizer.edge_inputs) ||
      !reader.Require(*nj, "normalizer", "node_output_norms", &node_norms) ||
      !reader.Vector(*node_norms, "normalizer.node_output_norms", config.node_output_size,
                     &normalizer.node_output_norms) ||
      !reader.Require(*nj, "normalizer", "edge_output_norms", &edge_norms) ||
      !reader.Vector(*edge_norms, "normalizer.edge_output_norms", config.edge_output_size,
                     &normalizer.edge_output_norms)) {
    return false;
  }

  const json* w = nullptr;
  if (!reader.Require(model, "", "weights", &w)) return false;
  const int l = config.latent_size;
  GraphNetworkParameters<float> parameters;
  if (!reader.Mlp(*w, "node_encoder", "weights", MlpLayerSizes(config, config.node_input_size, l),
                  &parameters.node_encoder) ||
      !reader.Mlp(*w, "edge_encoder", "weights", MlpLayerSizes(config, config.edge_input_size, l),
                  &parameters.edge_encoder)) {
    return false;
  }
  auto read_blocks = [&](const char* key, int expected, const char* count_key,
                         std::vector<BlockParameters<float>>* result) {
    const std::string parent = std::string("weights.") + key;
    const json* blocks = nullptr;
    if (!reader.Require(*w, "weights", key, &blocks)) return false;
    if (!blocks->is_array() || static_cast<int>(blocks->size()) != expected) {
      return reader.Fail(parent, "expected an array of " + std::to_string(expected) +
                                     " blocks (architecture." + count_key + "), found " +
                                     Reader::Show(*blocks));
    }
    result->resize(expected);
    for (int k = 0; k < expected; ++k) {
      const std::string path = parent + "[" + std::to_string(k) + "]";
      BlockParameters<float>& block = (*result)[k];
      if (!reader.Mlp((*blocks)[k], "edge_mlp", path, MlpLayerSizes(config, 3 * l, l),
                      &block.edge_mlp) ||
          !reader.Mlp((*blocks)[k], "node_mlp", path, MlpLayerSizes(config, 2 * l, l),
                      &block.node_mlp)) {
        return false;
      }
    }
    return true;
  };
  if (!read_blocks("blocks", config.num_blocks, "num_blocks", &parameters.blocks)) return false;
  const std::vector<int> no_layers(1, l);
  if (!reader.Mlp(*w, "node_decoder", "weights",
                  config.node_output_size > 0 ? MlpLayerSizes(config, l, config.node_output_size)
                                              : no_layers,
                  &parameters.node_decoder) ||
      !reader.Mlp(*w, "edge_decoder", "weights",
                  config.edge_output_size > 0 ? MlpLayerSizes(config, l, config.edge_output_size)
                                              : no_layers,
                  &parameters.edge_decoder)) {
    return false;
  }
  if (config.is_multilevel() &&
      (!read_blocks("coarse_blocks", config.num_level_blocks, "num_level_blocks",
                    &parameters.coarse_blocks) ||
       !reader.Mlp(*w, "prolongation", "weights", MlpLayerSizes(config, 2 * l, l),
                   &parameters.prolongation) ||
       !read_blocks("up_blocks", config.num_level_blocks, "num_level_blocks",
                    &parameters.up_blocks))) {
    return false;
  }

  json metadata = json::object();
  if (const auto it = model.find("metadata"); it != model.end()) {
    if (!it->is_object()) {
      return reader.Fail("metadata", "expected an object, found " + Reader::Show(*it));
    }
    metadata = *it;
  }
  // The pieces are read; what remains is how they fit together (e.g. norms > 0).
  if (!GraphNetwork::CheckConsistency(config, parameters, normalizer, &problem)) {
    return Fail(error, source + ": " + problem);
  }
  std::optional<GraphNetwork> built;
  const bool created = GraphNetwork::Create(config, parameters, normalizer, &built, &problem);
  GNN_CHECK(created, problem);  // CheckConsistency accepted the same pieces
  *built->mutable_metadata() = std::move(metadata);
  *network = std::move(built);
  return true;
}

bool ParseModel(const std::string& text, const std::string& source,
                std::optional<GraphNetwork>* network, std::string* error) {
  const json model = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (model.is_discarded()) {
    ParseErrorCollector collector;
    json::sax_parse(text, &collector);
    return Fail(error,
                source + ": not valid JSON (truncated or corrupted file?): " + collector.message);
  }
  return ModelFromJson(model, source, network, error);
}

bool LoadModel(const std::string& path, std::optional<GraphNetwork>* network,
               std::string* error) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return Fail(error, path + ": cannot open the file for reading");
  std::ostringstream text;
  text << file.rdbuf();
  if (file.bad()) return Fail(error, path + ": read error");
  return ParseModel(text.str(), path, network, error);
}

bool SaveModel(const GraphNetwork& network, const std::string& path, std::string* error) {
  // The loader accepts only an object; refuse to write a file it would reject.
  if (!network.metadata().is_object()) {
    return Fail(error, path + ": metadata: expected an object, found " +
                           Reader::Show(network.metadata()));
  }
  // Metadata is the one part of the document that code fills with arbitrary strings; the strict
  // dump would throw on bytes that are not UTF-8. Check before opening, so that a model that
  // cannot be written leaves the file as it was.
  std::string key, problem;
  if (!CheckUtf8(network.metadata(), "metadata", &key, &problem)) {
    return Fail(error, path + ": " + key + ": " + problem);
  }
  // Every string is UTF-8 now, so `replace` changes nothing; it only makes dump unable to throw.
  const std::string text = ModelToJson(network).dump(1, ' ', false, json::error_handler_t::replace);
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) return Fail(error, path + ": cannot open the file for writing");
  file << text << "\n";
  file.flush();
  if (!file) return Fail(error, path + ": write error");
  return true;
}

}  // namespace gnn
