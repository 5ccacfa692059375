// rodsim generate (Table-1 trajectories -> data set file) and rodsim train (data set -> model file
// with the command, seed and data description in its metadata).
#include "learning.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>

#include <unistd.h>  // getpid

#include "assembly_samples.h"
#include "cli.h"
#include "mpi_shards.h"
#include "gnn/model_file.h"
#include "gnn/trainer.h"
#include "rod/rod_dataset.h"
#include "rod/rod_learned_warm_start.h"

namespace rodsim {

const char* const kGenerateUsage = R"(usage: rodsim generate --scenario bending_rod|helix|tree|net --out FILE [options]
  --scenario S       bending_rod, helix (Table 1), tree or net: rod assemblies drawn from ranges
                     of the tree and net generators' keys (apps/rodsim/assembly_samples.h; tree:
                     depth, branching, branch angle, taper, E, segments, 28..400 segments; net:
                     4..8 rows and columns, spacing, segments per cell, radius, E, corners or
                     edges pinned, 48..448 segments); --cg-tolerances solves their exact targets
                     with tree LDL^T (trees) or the block Cholesky (nets, loops)
  --trajectories N   trajectories (default 256; the paper uses 256 training, 100 validation)
  --steps N          steps per trajectory (default 50)
  --seed S           seed of the Table-1 sampling (default 1; use another for validation)
  --threads T        threads over trajectories (default 2)
  --encoding E       paper (world positions, dlambda from scratch; default) or correction
                     (rod-relative positions, dlambda minus the previous step's),
                     projection_correction (dlambda minus the projection(4) guess) or rhs_scaled
                     (rod-relative positions, b / max|b| as edge inputs, dlambda / max|b|) or
                     step_correction (the step's whole correction: the step's final lambda
                     minus the previous step's final lambda, one sample per step after a
                     trajectory's first, encoded at the prediction with the first outer
                     iteration's system; for rodsim --step-model); rod/rod_graph.h
  --residual-input   with any --encoding, also feed per joint the base guess's residual
                     D_j^-1 (b - S x_base)_j (D_j the joint's 6x6 diagonal block of S; x_base the
                     target's base guess, zero without one) as six more edge inputs
  --scale-by-residual  with --residual-input, divide each sample's target and residual input by
                     the residual input's largest entry (the guess is the base plus that scale
                     times the output): an O(1) target in every outer iteration (rod/rod_graph.h)
  --record-outer-iterations W  first (default) or all: one sample per step (the first outer
                     iteration) or one per outer iteration, each with that iteration's system,
                     base guess (projection(4) over the earlier steps' same iteration) and
                     residual
  --system-blocks    also store each sample's projection matrix S (for --loss energy in train)
  --cg-tolerances L  drive trajectory t by Jacobi-CG at tolerance L[t % |L|] (e.g. 1e-2,1e-4,1e-6)
                     instead of the direct solver, so the states and previous multipliers are
                     those of run time; the dlambda targets stay exact
Simulates the scenario's trajectories (Table-1 rods, or random trees or nets) with the direct
solver and writes one sample per step (the first outer iteration, or every one with
--record-outer-iterations all: input graph, converged dlambda and the applied dp); format in
rod/rod_dataset.h.
Over MPI (rodsim built with it): mpiexec -n K rodsim generate ... gives each rank a contiguous
shard of the trajectories (--threads threads each); rank 0 shows its shard's progress and writes
the file the serial run writes, byte for byte.
)";

const char* const kTrainUsage = R"(usage: rodsim train --data FILE --validation FILE --out MODEL.json [options]
  --epochs N         maximum epochs (default 30)
  --batch N          samples per Adam step (default 32)
  --learning-rate R  Adam learning rate (default 1e-3, the paper's)
  --blocks M         GN blocks (default 3, in 0..16)  --layers L  MLP layers (default 2, in 1..8)
  --width W          latent size and hidden width of every MLP (default 32, in 1..1024)
  --levels N         multilevel network (graph U-Net, docs/gnn.md): up to N coarse levels of the
                     rod's graph (default 0: single-level); --level-blocks K coarse and up blocks
                     per level (default 1), --min-coarse-nodes C (default 4)
  --patience P       early-stopping patience in epochs (default 5)
  --seed S           shuffling and initialisation seed (default 1)
  --checkpoint FILE  write the best model every epoch
  --threads T        threads over the samples of a mini-batch (default 2; results identical)
  --loss L           mse (the paper's: max-abs normalised outputs; default) or energy (the
                     energy norm of the multipliers' error relative to the zero guess's, in S,
                     plus --node-weight times the MSE of dp; needs --system-blocks data) or
                     log_energy (log10 of that ratio: its mean is the geometric mean) or
                     log_jacobi (the same in the norm e' diag(S) e)
  --node-weight W    weight of the dp term of the energy loss (default 0.1)
  --energy-reference R  zero (default): the energy error relative to the zero guess's; base:
                     relative to the base guess's (correction encodings)
  --lr-decay F       learning rate factor per epoch, in (0, 1] (default 1)
  --initial MODEL    start from this model's weights and normaliser (fine-tuning; with
                     --learning-rate 1e-30 and --epochs 1 it reports MODEL's loss on the data)
Trains COPINGNet on data of one encoding (both sets must share it) and writes the model with the
encoding, the command, seed and data description in its metadata.
)";

namespace {

std::string CommandLine(int argc, char** argv) {
  std::string line = "rodsim";
  for (int i = 1; i < argc; ++i) line += std::string(" ") + argv[i];
  return line;
}

void CheckParent(const std::string& flag, const std::string& path) {
  const std::filesystem::path parent = std::filesystem::absolute(path).parent_path();
  if (!std::filesystem::is_directory(parent)) {
    throw UsageError(flag + ": directory '" + parent.string() + "' does not exist");
  }
}

}  // namespace

namespace {

// A data set as the bytes of its file (SaveDataset's format, which LoadDataset reads back bit
// for bit), through a file of this process in the temporary directory: how shards travel to rank 0.
std::filesystem::path ShardFile() {
  return std::filesystem::temp_directory_path() /
         ("rodsim_shard_" + std::to_string(static_cast<long long>(getpid())) + "_" +
          std::to_string(World().rank) + ".bin");
}

std::string DatasetBytes(const rod::RodDataset& dataset) {
  const std::filesystem::path path = ShardFile();
  std::string error;
  if (!rod::SaveDataset(path.string(), dataset, &error)) throw UsageError(error);
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::remove(path);
  return bytes;
}

rod::RodDataset DatasetFromBytes(const std::string& bytes) {
  const std::filesystem::path path = ShardFile();
  {
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw UsageError(path.string() + ": cannot write a shard");
  }
  rod::RodDataset dataset;
  std::string error;
  const bool loaded = rod::LoadDataset(path.string(), &dataset, &error);
  std::filesystem::remove(path);
  if (!loaded) throw UsageError("a shard from another rank: " + error);
  return dataset;
}

}  // namespace

int Generate(int argc, char** argv) {
  auto flags = ParseFlags(argc, argv, 2,
                          {"--scenario", "--out", "--trajectories", "--steps", "--seed", "--threads",
                           "--encoding", "--cg-tolerances", "--record-outer-iterations"},
                          {"--quiet", "--system-blocks", "--residual-input",
                           "--scale-by-residual"});
  if (!flags.count("--scenario")) {
    throw UsageError("--scenario bending_rod|helix|tree|net is required");
  }
  if (!flags.count("--out")) throw UsageError("--out FILE is required");
  rod::DatasetOptions options;
  if (AssemblySamplerByName(flags["--scenario"], &options.assembly_sampler,
                            &options.assembly_ranges)) {
    options.assembly_name = flags["--scenario"];
  } else if (!rod::ParseScenario(flags["--scenario"], &options.scenario)) {
    throw UsageError("--scenario: '" + flags["--scenario"] +
                     "' is not one of bending_rod, helix, tree, net");
  }
  if (flags.count("--trajectories")) {
    options.num_trajectories = ParseInt("--trajectories", flags["--trajectories"], 1, 1'000'000);
  }
  if (flags.count("--steps")) options.num_steps = ParseInt("--steps", flags["--steps"], 1, 1'000'000);
  if (flags.count("--seed")) {
    options.seed = static_cast<uint64_t>(ParseInt("--seed", flags["--seed"], 0, 2'000'000'000));
  }
  if (flags.count("--threads")) options.num_threads = ParseInt("--threads", flags["--threads"], 1, 64);
  if (flags.count("--encoding")) {
    if (flags["--encoding"] == "paper") {
      options.encoding = rod::RodEncoding::Paper();
    } else if (flags["--encoding"] == "correction") {
      options.encoding = rod::RodEncoding::Correction();
    } else if (flags["--encoding"] == "projection_correction") {
      options.encoding = rod::RodEncoding::ProjectionCorrection();
    } else if (flags["--encoding"] == "rhs_scaled") {
      options.encoding = rod::RodEncoding::RhsScaled();
    } else if (flags["--encoding"] == "step_correction") {
      options.encoding = rod::RodEncoding::StepCorrection();
    } else {
      throw UsageError("--encoding: '" + flags["--encoding"] +
                       "' is not one of paper, correction, projection_correction, rhs_scaled, "
                       "step_correction");
    }
  }
  options.encoding.residual_input = flags.count("--residual-input") > 0;
  options.encoding.scale_by_residual = flags.count("--scale-by-residual") > 0;
  if (options.encoding.scale_by_residual &&
      (!options.encoding.residual_input ||
       options.encoding.target == rod::RodTarget::kScaledByRhs)) {
    throw UsageError("--scale-by-residual needs --residual-input and an --encoding other than "
                     "rhs_scaled");
  }
  if (flags.count("--record-outer-iterations")) {
    std::string error;
    if (!rod::ParseOuterIterationSet("--record-outer-iterations",
                                     flags["--record-outer-iterations"],
                                     &options.record_outer_iterations, &error)) {
      throw UsageError(error);
    }
    if (options.encoding.predicts_step() &&
        options.record_outer_iterations == rod::OuterIterationSet::kAll) {
      throw UsageError("--record-outer-iterations all: not with --encoding step_correction, "
                       "which has one sample per step (the step's final multipliers)");
    }
  }
  options.record_system_blocks = flags.count("--system-blocks") > 0;
  if (flags.count("--cg-tolerances")) {
    std::stringstream list(flags["--cg-tolerances"]);
    std::string item;
    while (std::getline(list, item, ',')) {
      options.cg_tolerances.push_back(ParseDouble("--cg-tolerances", item, 1e-300, 1));
    }
    if (options.cg_tolerances.empty()) throw UsageError("--cg-tolerances: empty list");
  }
  CheckParent("--out", flags["--out"]);
  // Under mpiexec each rank simulates its contiguous shard of the trajectories (the seeds are
  // those of the serial run) and rank 0 writes the gathered set: the serial run's bytes.
  const MpiWorld& world = World();
  if (world.size > 1) {
    if (world.size > options.num_trajectories) {
      throw UsageError("mpiexec -n " + std::to_string(world.size) + ": more ranks than the " +
                       std::to_string(options.num_trajectories) + " trajectories (--trajectories)");
    }
    options.shard_index = world.rank;
    options.num_shards = world.size;
  }
  const bool quiet = flags.count("--quiet") > 0;
  if (!quiet && world.rank == 0) {
    const int num_ranks = world.size;
    options.progress = [num_ranks](int done, int total) {
      if (num_ranks > 1) {
        std::fprintf(stderr, "\rrodsim generate: rank 0 (of %d): trajectory %d/%d (%.0f%%)   ",
                     num_ranks, done, total, 100.0 * done / total);
      } else {
        std::fprintf(stderr, "\rrodsim generate: trajectory %d/%d (%.0f%%)   ", done, total,
                     100.0 * done / total);
      }
      if (done == total) std::fprintf(stderr, "\n");
    };
  }
  const auto start = std::chrono::steady_clock::now();
  rod::RodDataset dataset;
  std::string error;
  const bool generated = rod::GenerateDataset(options, &dataset, &error);
  if (world.size > 1) {
    if (!AllRanksOk(generated)) {
      throw UsageError(generated ? "another rank could not generate its trajectories" : error);
    }
    const std::vector<std::string> shards = GatherOnRankZero(DatasetBytes(dataset));
    if (world.rank != 0) return 0;
    rod::RodDataset merged;
    merged.encoding = options.encoding;
    for (const std::string& bytes : shards) {
      rod::RodDataset shard = DatasetFromBytes(bytes);
      for (gnn::Sample& sample : shard.samples) merged.samples.push_back(std::move(sample));
      for (rod::SystemBlocks& system : shard.systems) merged.systems.push_back(std::move(system));
    }
    rod::DatasetOptions whole = options;
    whole.shard_index = 0;
    whole.num_shards = 1;
    merged.metadata = rod::DatasetMetadata(whole, static_cast<int>(merged.samples.size()));
    dataset = std::move(merged);
  } else if (!generated) {
    throw UsageError(error);
  }
  dataset.metadata["command"] = CommandLine(argc, argv);
  if (!rod::SaveDataset(flags["--out"], dataset, &error)) throw UsageError(error);
  std::printf("rodsim generate: %zu samples from %d %s trajectories in %.1f s -> %s\n",
              dataset.samples.size(), options.num_trajectories,
              options.assembly_sampler ? options.assembly_name.c_str()
                                       : rod::ScenarioToString(options.scenario),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
              flags["--out"].c_str());
  return 0;
}

int Train(int argc, char** argv) {
  auto flags = ParseFlags(argc, argv, 2,
                          {"--data", "--validation", "--out", "--epochs", "--batch",
                           "--learning-rate", "--blocks", "--layers", "--width", "--levels",
                           "--level-blocks", "--min-coarse-nodes", "--patience",
                           "--seed", "--checkpoint", "--threads", "--loss", "--node-weight", "--initial", "--lr-decay", "--energy-reference"},
                          {"--quiet"});
  for (const char* required : {"--data", "--validation", "--out"}) {
    if (!flags.count(required)) throw UsageError(std::string(required) + " FILE is required");
  }
  CheckParent("--out", flags["--out"]);
  const std::string loss_name = flags.count("--loss") ? flags["--loss"] : "mse";
  if (loss_name != "mse" && loss_name != "energy" && loss_name != "log_energy" &&
      loss_name != "log_jacobi") {
    throw UsageError("--loss: '" + loss_name + "' is not one of mse, energy, log_energy, log_jacobi");
  }
  if (loss_name == "mse" && (flags.count("--energy-reference") || flags.count("--node-weight"))) {
    throw UsageError("--energy-reference and --node-weight belong to the energy losses, not to "
                     "--loss mse");
  }
  const double node_weight =
      flags.count("--node-weight") ? ParseDouble("--node-weight", flags["--node-weight"], 0, 1e6) : 0.1;
  // The architecture flags are checked before the data sets load (hundreds of MB for the
  // shipped recipes), so a bad value is reported at once; the paper's 3 blocks, 2 layers, 32.
  const gnn::GraphNetworkConfig paper = gnn::GraphNetworkConfig::Paper(1, 1, 1, 1);
  const int num_blocks =
      flags.count("--blocks") ? ParseInt("--blocks", flags["--blocks"], 0, 16) : paper.num_blocks;
  const int num_mlp_layers =
      flags.count("--layers") ? ParseInt("--layers", flags["--layers"], 1, 8) : paper.num_mlp_layers;
  const int width =
      flags.count("--width") ? ParseInt("--width", flags["--width"], 1, 1024) : paper.latent_size;
  const int max_num_levels = flags.count("--levels")
                                 ? ParseInt("--levels", flags["--levels"], 0, gnn::kMaxNumLevels)
                                 : paper.max_num_levels;
  rod::RodDataset training, validation;
  std::string error;
  if (!rod::LoadDataset(flags["--data"], &training, &error)) throw UsageError(error);
  if (!rod::LoadDataset(flags["--validation"], &validation, &error)) throw UsageError(error);
  if (!(training.encoding == validation.encoding)) {
    throw UsageError("--validation: encoding " + validation.encoding.ToJson().dump() +
                     " differs from the training data's " + training.encoding.ToJson().dump());
  }
  std::unique_ptr<gnn::Loss> loss;
  if (loss_name != "mse") {
    const std::string reference =
        flags.count("--energy-reference") ? flags["--energy-reference"] : "zero";
    if (reference != "zero" && reference != "base") {
      throw UsageError("--energy-reference: '" + reference + "' is not one of zero, base");
    }
    loss = rod::RodEnergyLoss::Create(training, &validation, node_weight, &error,
                                      reference == "base", loss_name != "energy",
                                      loss_name == "log_jacobi");
    if (loss == nullptr) throw UsageError("--loss energy: " + error);
  } else {
    loss = std::make_unique<gnn::MseLoss>();
  }
  gnn::GraphNetworkConfig config = gnn::GraphNetworkConfig::Paper(
      rod::RodGraph::kNodeInputSize, training.encoding.edge_input_size(),
      rod::RodGraph::kNodeOutputSize, rod::RodGraph::kEdgeOutputSize);
  config.num_blocks = num_blocks;
  config.num_mlp_layers = num_mlp_layers;
  config.hidden_width = config.latent_size = width;
  config.max_num_levels = max_num_levels;
  if ((flags.count("--level-blocks") || flags.count("--min-coarse-nodes")) &&
      !config.is_multilevel()) {
    throw UsageError("--level-blocks and --min-coarse-nodes belong to a multilevel network "
                     "(--levels N with N >= 1)");
  }
  if (flags.count("--level-blocks")) {
    config.num_level_blocks = ParseInt("--level-blocks", flags["--level-blocks"], 1, 16);
  }
  if (flags.count("--min-coarse-nodes")) {
    config.min_coarse_nodes =
        ParseInt("--min-coarse-nodes", flags["--min-coarse-nodes"], 1, 1'000'000);
  }
  gnn::TrainerOptions options;
  options.max_num_epochs = flags.count("--epochs") ? ParseInt("--epochs", flags["--epochs"], 1, 100000) : 30;
  options.batch_size = flags.count("--batch") ? ParseInt("--batch", flags["--batch"], 1, 100000) : 32;
  options.adam.learning_rate =
      flags.count("--learning-rate") ? ParseDouble("--learning-rate", flags["--learning-rate"], 0, 1) : 1e-3;
  if (flags.count("--lr-decay")) {
    options.learning_rate_decay =
        ParseDouble("--lr-decay", flags["--lr-decay"], 1e-300, std::nextafter(1.0, 2.0));
  }
  options.early_stopping_patience =
      flags.count("--patience") ? ParseInt("--patience", flags["--patience"], 0, 100000) : 5;
  const uint64_t seed =
      flags.count("--seed") ? static_cast<uint64_t>(ParseInt("--seed", flags["--seed"], 0, 2'000'000'000)) : 1;
  options.seed = seed;
  options.num_threads = flags.count("--threads") ? ParseInt("--threads", flags["--threads"], 1, 64) : 2;
  if (flags.count("--checkpoint")) {
    options.checkpoint_path = flags["--checkpoint"];
    options.checkpoint_interval = 1;
  }
  if (!flags.count("--quiet")) {
    options.progress_callback = [](const gnn::EpochReport& report) {
      std::fprintf(stderr, "rodsim train: epoch %d train %.4e validation %.4e\n", report.epoch,
                   report.train_loss, report.validation_loss);
    };
  }
  // The architecture comes from the flags and the data's encoding: check it before CreateRandom.
  if (!config.IsValid(&error)) {
    throw UsageError("--blocks/--layers/--width/--levels/--level-blocks: " + error);
  }
  gnn::GraphNetwork network = gnn::GraphNetwork::CreateRandom(config, seed);
  if (!network.SetNormalizer(rod::RodNormalizerLayout(training.encoding), &error)) {
    throw UsageError(flags["--data"] + ": " + error);
  }
  if (training.encoding.has_base_guess()) {
    // Residual learning: start from the base guess (zero correction) by zeroing the edge
    // decoder's last layer, so the first epoch's loss is the base's, not a random network's.
    gnn::GraphNetworkParameters<float> parameters = network.parameters();
    if (!parameters.edge_decoder.weights.empty()) {
      parameters.edge_decoder.weights.back().setZero();
      parameters.edge_decoder.biases.back().setZero();
      if (!network.SetParameters(parameters, &error)) throw UsageError(error);
    }
  }
  if (flags.count("--initial")) {
    const rod::RodNetwork initial = rod::LoadRodNetwork(flags["--initial"], &error);
    if (initial.network == nullptr) throw UsageError("--initial: " + error);
    if (!(initial.encoding == training.encoding)) {
      throw UsageError("--initial: the model's encoding " + initial.encoding.ToJson().dump() +
                       " differs from the data's " + training.encoding.ToJson().dump());
    }
    network = *initial.network;
    *network.mutable_metadata() = nlohmann::json::object();
    options.fit_normalizer = false;
  }
  // Set before training so that checkpoints run with the right encoding too.
  (*network.mutable_metadata())["rod_encoding"] = training.encoding.ToJson();
  gnn::Trainer trainer(options);
  const gnn::TrainingSummary summary =
      trainer.Train(training.samples, &validation.samples, *loss, &network);
  std::printf("%s\n", summary.BriefReport().c_str());
  if (summary.termination == gnn::TrainingTermination::kInvalidInput ||
      summary.termination == gnn::TrainingTermination::kNonFiniteLoss) {
    throw UsageError("training failed: " + summary.message);
  }
  nlohmann::json& metadata = *network.mutable_metadata();
  metadata["command"] = CommandLine(argc, argv);
  metadata["seed"] = seed;
  metadata["training_data"] = training.metadata;
  metadata["validation_data"] = validation.metadata;
  metadata["training"] = {{"termination", std::string(gnn::TrainingTerminationName(summary.termination))},
                          {"epochs", summary.train_loss.size()},
                          {"best_epoch", summary.best_epoch},
                          {"train_loss", summary.train_loss},
                          {"validation_loss", summary.validation_loss},
                          {"loss", loss_name == "mse"
                                       ? std::string("mse on max-abs normalised outputs")
                                       : std::string(loss_name != "energy" ? "log10 of the " : "") +
                                         (loss_name == "log_jacobi" ? "Jacobi norm (diag S)"
                                                                    : "energy norm") +
                                         " of the dlambda error relative to the " +
                                         (flags.count("--energy-reference") &&
                                                  flags["--energy-reference"] == "base"
                                              ? "base guess's"
                                              : "zero guess's") +
                                         ", plus " + std::to_string(node_weight) +
                                         " x mse of max-abs normalised dp"}};
  if (!gnn::SaveModel(network, flags["--out"], &error)) throw UsageError(error);
  std::printf("rodsim train: wrote %s\n", flags["--out"].c_str());
  return 0;
}

}  // namespace rodsim
