// The JSON model file (nlohmann-json): format version, architecture, weights, normalisation
// statistics and free-form metadata. Loading validates every key, shape and value and names what
// is wrong; a saved and reloaded model predicts bit-identically (floats are written exactly).
#ifndef GNN_MODEL_FILE_H_
#define GNN_MODEL_FILE_H_

#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>

#include "gnn/graph_network.h"

namespace gnn {

/// The value of the "format" key.
inline constexpr const char* kModelFormatName = "warmstart-gnn-model";
/// The value of the "format_version" key this code writes and reads.
inline constexpr int kModelFormatVersion = 1;

/// A model file that cannot be read, parsed or validated. what() reads
/// "<source>: <key>: <problem>", e.g. "m.json: weights.blocks[0].edge_mlp[0].weight: expected
/// shape 32x96, found 32x64".
class ModelFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The JSON document of `network` (see docs/gnn.md for every key).
nlohmann::json ModelToJson(const GraphNetwork& network);
/// Builds a network from a JSON document; throws ModelFileError naming the key, the expected and
/// the found shape or value. `source` names the document in messages.
GraphNetwork ModelFromJson(const nlohmann::json& model, const std::string& source = "model");
/// Parses JSON text (truncated or malformed text throws ModelFileError) and calls ModelFromJson.
GraphNetwork ParseModel(const std::string& text, const std::string& source = "model");
/// Reads and parses the file at `path`; throws ModelFileError.
GraphNetwork LoadModel(const std::string& path);
/// Writes `network` to `path`; throws ModelFileError if the file cannot be written.
void SaveModel(const GraphNetwork& network, const std::string& path);

/// Non-throwing LoadModel: false with the message in *error, *network untouched.
bool TryLoadModel(const std::string& path, std::optional<GraphNetwork>* network,
                  std::string* error);
/// Non-throwing SaveModel.
bool TrySaveModel(const GraphNetwork& network, const std::string& path, std::string* error);

}  // namespace gnn

#endif  // GNN_MODEL_FILE_H_
