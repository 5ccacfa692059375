// The JSON model file (nlohmann-json): format version, architecture, weights, normalisation
// statistics and free-form metadata. Loading validates every key, shape and value and names what
// is wrong; a saved and reloaded model predicts bit-identically (floats are written exactly).
#ifndef GNN_MODEL_FILE_H_
#define GNN_MODEL_FILE_H_

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "gnn/graph_network.h"

namespace gnn {

/// The value of the "format" key.
inline constexpr const char* kModelFormatName = "warmstart-gnn-model";
/// The newest "format_version" this code reads and writes: 2 adds the multilevel architecture.
inline constexpr int kModelFormatVersion = 2;
/// The version written for a single-level network (max_num_levels = 0), so that its file is the
/// same as before version 2 existed and older readers still load it. Both versions are read.
inline constexpr int kSingleLevelModelFormatVersion = 1;

// Every function that reads or writes returns false with "<source>: <key>: <problem>" in *error,
// e.g. "m.json: weights.blocks[0].edge_mlp[0].weight: expected shape 32x96, found 32x64", and
// then leaves its output (the network, or the file when the model cannot be serialised or the
// file cannot be opened) untouched. Nothing here throws.

/// The JSON document of `network` (see docs/gnn.md for every key).
nlohmann::json ModelToJson(const GraphNetwork& network);
/// Builds a network from a JSON document into *network; false if a key is missing or a type,
/// shape or value is wrong (the message names the key, the expected and the found shape or value).
/// `source` names the document in messages.
bool ModelFromJson(const nlohmann::json& model, const std::string& source,
                   std::optional<GraphNetwork>* network, std::string* error);
/// Parses JSON text (truncated or malformed text is "<source>: not valid JSON ...") and calls
/// ModelFromJson.
bool ParseModel(const std::string& text, const std::string& source,
                std::optional<GraphNetwork>* network, std::string* error);
/// Reads the file at `path` and calls ParseModel with the path as source.
bool LoadModel(const std::string& path, std::optional<GraphNetwork>* network, std::string* error);
/// Writes `network` to `path`. False if the metadata is not a JSON object or holds a string or key
/// that is not UTF-8 (the message names it, e.g. "m.json: metadata.command: invalid UTF-8 in a
/// string ..."; the file is then not opened), or if the file cannot be opened or written (a failed
/// write may leave a partial file).
bool SaveModel(const GraphNetwork& network, const std::string& path, std::string* error);

}  // namespace gnn

#endif  // GNN_MODEL_FILE_H_
