// The rod network per rank with its halo (adapters/rod/petsc), run by ctest under mpiexec with one
// and with two ranks: its rows equal the serial network's on the whole system (the shipped net
// model and the paper-encoding model, and random networks for the targets no shipped model
// uses), a halo one hop shallower than the receptive field does not, a failure on one rank gives
// the zero guess on all and is counted, and bad input is refused with its problem named.
#include <gtest/gtest.h>
#include <petscksp.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "held_out_net.h"
#include "bridge/learned_warm_start.h"
#include "gnn/graph_network.h"
#include "rod/assembly_generators.h"
#include "rod/paper_scenarios.h"
#include "rod/rod_learned_warm_start.h"
#include "rod/rod_petsc_learned_guess.h"
#include "rod/rod_simulator.h"
#include "rod/step_context.h"
#include "warmstart_petsc/eigen_conversion.h"
#include "warmstart_petsc/stopping_rule.h"
#include "warmstart_petsc/warm_start_guess.h"

namespace rod {
namespace {

using warmstart::petsc::LocalRows;

// The distributed rows against the serial ones, relative to the largest serial entry of each
// system. The network runs the same float operations in the same order on a rank's subgraph as
// on the whole graph (each column of a layer is computed alone, each node sums its incoming
// edges in joint order), so without a projection base the rows are equal: measured 0.
constexpr double kSameOperations = 0.0;
// The projection base is formed with PETSc's reductions, in another summation order than Eigen's
// (measured up to 6e-14 of the largest entry). Cast to float as an edge input, such a difference
// can move an input by one float ulp and the network's float outputs by a few ulps (6e-8 each):
// 1e-6 bounds that, far below the 3e-2 that one hop less of halo changes (tested below).
constexpr double kProjectionBaseRounding = 1e-6;
constexpr int kSteps = 6;

std::string SourceDir() {
  const char* dir = std::getenv("WARMSTART_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

int Rank() {
  int rank = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  return rank;
}

int Size() {
  int size = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  return size;
}

// The paper's bending rod (one rod, pinned at one end) under gravity: a chain, where the halo
// must reach num_blocks - 1 joints upstream of a rank's first joint.
RodModel PaperRod() {
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build({PaperBendingRod()}, effects, &model, &error)) << error;
  return model;
}

// The serial side of every comparison: each step's first-outer-iteration system, state and the
// serial network's guess (bridge::LearnedWarmStart over RodGraphEncoding, the encoding of
// RodLearnedWarmStart, without scaling), and the solution it then observes. The steps start from
// zero, so the recorded sequence does not depend on the network.
struct SerialRun {
  std::vector<warmstart::SparseMatrix> matrices;
  std::vector<warmstart::Vector> rhs, guesses, solutions;
  std::vector<RodState> states;
};

class SerialRecorder final : public warmstart::WarmStart {
 public:
  SerialRecorder(const RodNetwork& network, SerialRun* run)
      : learned_(network.network, std::make_shared<RodGraphEncoding>(network.encoding)), run_(run) {}
  std::string Name() const override { return "serial recorder"; }
  const bridge::LearnedWarmStartStatistics& statistics() const { return learned_.statistics(); }

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& b,
                      warmstart::Vector* guess) override {
    if (outer_iteration_ == 0 && op.sparse_matrix() != nullptr && RodContextOf(op) != nullptr) {
      run_->matrices.push_back(*op.sparse_matrix());
      run_->rhs.push_back(b);
      run_->states.push_back(*RodContextOf(op)->state);
      warmstart::Vector serial;
      learned_.PredictGuess(op, b, &serial);
      run_->guesses.push_back(serial);
    }
    guess->setZero(op.rows());
  }
  void DoObserveSolution(const warmstart::LinearOperator& op, const warmstart::Vector& b,
                         const warmstart::Vector& solution) override {
    if (outer_iteration_ == 0 && run_->solutions.size() < run_->guesses.size()) {
      run_->solutions.push_back(solution);
      learned_.ObserveSolution(op, b, solution);
    }
  }
  void DoBeginOuterIteration(int outer_iteration) override { outer_iteration_ = outer_iteration; }
  bool DoHasInformedGuess(int) const override { return false; }

 private:
  bridge::LearnedWarmStart learned_;
  SerialRun* run_;
  int outer_iteration_ = 0;
};

SerialRun RunSerially(const RodModel& model, const RodNetwork& network) {
  SerialRun run;
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(2);
  std::string error;
  auto simulator = RodSimulator::Create(model, options, &error);
  EXPECT_NE(simulator, nullptr) << error;
  if (simulator == nullptr) return run;
  SerialRecorder recorder(network, &run);
  simulator->set_warm_start(&recorder);
  RodState state = MakeInitialState(model);
  for (int step = 0; step < kSteps; ++step) EXPECT_TRUE(simulator->Step(&state).finite);
  EXPECT_EQ(recorder.statistics().num_encoding_failures, 0) << recorder.statistics().last_error;
  EXPECT_EQ(run.guesses.size(), static_cast<size_t>(kSteps));
  EXPECT_EQ(run.solutions.size(), run.guesses.size());
  return run;
}

RodNetwork LoadShipped(const std::string& file) {
  std::string error;
  RodNetwork network = LoadRodNetwork(SourceDir() + "/models/" + file, &error);
  EXPECT_NE(network.network, nullptr) << error;
  return network;
}

// A random network of the paper's architecture for an encoding no shipped model uses (the
// comparison is of the encoding and the halo, not of the weights).
RodNetwork RandomNetwork(const RodEncoding& encoding) {
  const bridge::EncodingShape shape = RodEncodingShape(encoding);
  const gnn::GraphNetworkConfig config = gnn::GraphNetworkConfig::Paper(
      shape.node_inputs, shape.edge_inputs, shape.node_outputs, shape.edge_outputs);
  return {std::make_shared<const gnn::GraphNetwork>(gnn::GraphNetwork::CreateRandom(config, 7)),
          encoding};
}

// Replays `run` through the distributed guess on PETSC_COMM_WORLD (FormGuess, then Observe of the
// serial solution, as the KSPGuess calls them) and returns the largest difference to the serial
// guess over all rows and steps, relative to each step's largest serial entry (all-reduced).
double ReplayDistributed(const RodModel& model, const RodNetwork& network, const SerialRun& run,
                         const RodPetscGuessOptions& options, RodPetscGuessStatistics* statistics) {
  std::string error;
  auto guess = RodPetscLearnedGuess::Create(PETSC_COMM_WORLD, network, model, options, &error);
  EXPECT_NE(guess, nullptr) << error;
  if (guess == nullptr) return INFINITY;
  double worst = 0;
  for (size_t k = 0; k < run.guesses.size(); ++k) {
    Mat a = nullptr;
    Vec b = nullptr, x = nullptr;
    EXPECT_EQ(warmstart::petsc::CreateDistributedMatrix(PETSC_COMM_WORLD, run.matrices[k], &a, 6), 0);
    EXPECT_EQ(warmstart::petsc::CreateDistributedVector(a, run.rhs[k], &b), 0);
    EXPECT_EQ(warmstart::petsc::CreateDistributedVector(a, run.solutions[k], &x), 0);
    LocalRows rows{PETSC_COMM_WORLD, a, 0, 0, 0, nullptr};
    PetscInt end = 0;
    VecGetOwnershipRange(b, &rows.first_row, &end);
    rows.num_local_rows = end - rows.first_row;
    VecGetSize(b, &rows.global_size);
    VecGetArrayRead(b, &rows.rhs);
    EXPECT_TRUE(guess->SetOwnedStateFrom(run.states[k], &error)) << error;
    std::vector<PetscScalar> rows_of_guess(rows.num_local_rows, 0.0);
    EXPECT_TRUE(guess->FormGuess(rows, rows_of_guess.data(), &error)) << error;
    const warmstart::Vector& serial = run.guesses[k];
    double difference = 0;
    for (PetscInt i = 0; i < rows.num_local_rows; ++i) {
      difference = std::max(difference, std::abs(rows_of_guess[i] - serial[rows.first_row + i]));
    }
    double global_difference = 0;
    MPI_Allreduce(&difference, &global_difference, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
    const double scale = serial.lpNorm<Eigen::Infinity>();
    EXPECT_GT(scale, 0.0) << "step " << k;
    worst = std::max(worst, global_difference / scale);
    const PetscScalar* solution = nullptr;
    VecGetArrayRead(x, &solution);
    guess->Observe(rows, solution);
    VecRestoreArrayRead(x, &solution);
    VecRestoreArrayRead(b, &rows.rhs);
    VecDestroy(&x);
    VecDestroy(&b);
    MatDestroy(&a);
  }
  if (statistics != nullptr) *statistics = guess->statistics();
  return worst;
}

void ExpectSerialRows(const char* what, const RodNetwork& network, const RodModel& model,
                      double tolerance) {
  ASSERT_NE(network.network, nullptr);
  const SerialRun run = RunSerially(model, network);
  RodPetscGuessStatistics statistics;
  const double worst = ReplayDistributed(model, network, run, {}, &statistics);
  if (Rank() == 0) {
    std::printf("%s on %d rank(s): largest difference to the serial guess %.3g of its largest "
                "entry; rank 0 sees %d segments and %d joints for its %d joints\n",
                what, Size(), worst, statistics.num_subgraph_segments,
                statistics.num_subgraph_joints, statistics.num_own_joints);
  }
  EXPECT_LE(worst, tolerance);
  EXPECT_EQ(statistics.num_inferences, kSteps);
  EXPECT_EQ(statistics.num_failures, 0) << statistics.last_error;
}

TEST(RodPetscLearnedGuessTest, ShippedNetModelGivesTheSerialRowsOnEveryRank) {
  ExpectSerialRows("models/net.json (projection correction), net", LoadShipped("net.json"),
                   HeldOutNet(), kProjectionBaseRounding);
}

TEST(RodPetscLearnedGuessTest, ShippedNetModelGivesTheSerialRowsOfARodOnEveryRank) {
  // The net model on one rod: its outputs change by 3% of the guess's largest entry with one hop
  // less of halo (below), so this comparison sees the halo. (models/bending.json's correction
  // barely reacts to its inputs, docs/learned_warm_start.md: it would not.)
  ExpectSerialRows("models/net.json (projection correction), rod", LoadShipped("net.json"),
                   PaperRod(), kProjectionBaseRounding);
}

TEST(RodPetscLearnedGuessTest, PaperEncodingModelGivesTheSerialRowsOnEveryRank) {
  // World positions, dlambda from scratch: no base guess, no exchange of joint rows.
  ExpectSerialRows("models/bending_mse.json (paper encoding), net",
                   LoadShipped("bending_mse.json"), HeldOutNet(), kSameOperations);
}

TEST(RodPetscLearnedGuessTest, CorrectionToPreviousGivesTheSerialRowsOnEveryRank) {
  ExpectSerialRows("random network, correction to previous, net",
                   RandomNetwork(RodEncoding::Correction()), HeldOutNet(), kSameOperations);
}

TEST(RodPetscLearnedGuessTest, RhsScaledTargetGivesTheSerialRowsOnEveryRank) {
  ExpectSerialRows("random network, rhs-scaled, net", RandomNetwork(RodEncoding::RhsScaled()),
                   HeldOutNet(), kSameOperations);
}

TEST(RodPetscLearnedGuessTest, HaloOneHopShallowerThanTheReceptiveFieldChangesTheRows) {
  // The checks above can fail: on a rod split between two ranks, with one hop less the second
  // rank's first joint gets another output (messages flow from a joint's segment a to b, so the
  // first rank, upstream, would not notice; on the small net the junctions, all owned by the
  // second rank, put every segment within one hop of its joints). On one rank every segment is an
  // own joint's end, so no halo is needed.
  if (Size() < 2) GTEST_SKIP() << "needs two ranks";
  const RodNetwork network = LoadShipped("net.json");
  ASSERT_NE(network.network, nullptr);
  const RodModel model = PaperRod();
  const SerialRun run = RunSerially(model, network);
  RodPetscGuessOptions options;
  options.halo_depth = network.network->config().num_blocks - 2;
  const double worst = ReplayDistributed(model, network, run, options, nullptr);
  if (Rank() == 0) std::printf("halo depth %d: largest difference %.3g\n", options.halo_depth, worst);
  EXPECT_GT(worst, 1e3 * kProjectionBaseRounding);
}

TEST(RodPetscLearnedGuessTest, FailureOnOneRankGivesZeroOnEveryRankAndIsCounted) {
  const RodNetwork network = LoadShipped("net.json");
  ASSERT_NE(network.network, nullptr);
  const RodModel model = HeldOutNet();
  const SerialRun run = RunSerially(model, network);
  ASSERT_FALSE(run.matrices.empty());
  std::string error;
  auto learned = RodPetscLearnedGuess::Create(PETSC_COMM_WORLD, network, model, {}, &error);
  ASSERT_NE(learned, nullptr) << error;
  const int failing_rank = Size() - 1;
  // Every rank but the last has its state; the last one never called SetOwnedState.
  if (Rank() != failing_rank) {
    ASSERT_TRUE(learned->SetOwnedStateFrom(run.states[0], &error)) << error;
  }
  Mat a = nullptr;
  Vec b = nullptr, x = nullptr;
  ASSERT_EQ(warmstart::petsc::CreateDistributedMatrix(PETSC_COMM_WORLD, run.matrices[0], &a, 6), 0);
  ASSERT_EQ(warmstart::petsc::CreateDistributedVector(a, run.rhs[0], &b), 0);
  VecDuplicate(b, &x);
  auto solve = [&](const warmstart::petsc::GuessOptions& options, PetscInt* iterations) {
    KSP ksp = nullptr;
    KSPGuess guess = nullptr;
    warmstart::petsc::CreateJacobiConjugateGradient(PETSC_COMM_WORLD, 1e-8, 10000, &ksp);
    warmstart::petsc::UseWarmStartGuess(ksp, options, &guess);
    if (options.type == warmstart::petsc::GuessType::kLearned) learned->Attach(guess);
    KSPSetOperators(ksp, a, a);
    VecSet(x, 1.0);  // ignored by a guess that falls back to zero
    KSPSolve(ksp, b, x);
    KSPGetIterationNumber(ksp, iterations);
    warmstart::petsc::GuessCounters counters;
    warmstart::petsc::GetGuessCounters(guess, &counters);
    KSPDestroy(&ksp);
    return counters;
  };
  PetscInt zero_iterations = 0, learned_iterations = 0;
  solve({.type = warmstart::petsc::GuessType::kZero}, &zero_iterations);
  const warmstart::petsc::GuessCounters counters =
      solve({.type = warmstart::petsc::GuessType::kLearned}, &learned_iterations);
  EXPECT_EQ(counters.num_predictions, 1);
  EXPECT_EQ(counters.num_rejected_guesses, 1);
  EXPECT_EQ(learned_iterations, zero_iterations);  // the zero guess on every rank
  if (Rank() == failing_rank) {
    EXPECT_NE(counters.last_error.find("no state: call SetOwnedState"), std::string::npos)
        << counters.last_error;
  } else {
    EXPECT_NE(counters.last_error.find("failed on another rank"), std::string::npos)
        << counters.last_error;
  }
  EXPECT_EQ(learned->statistics().num_failures, 1);
  EXPECT_EQ(learned->statistics().num_inferences, 0);
  // With the state on every rank the same guess is used and saves iterations.
  ASSERT_TRUE(learned->SetOwnedStateFrom(run.states[0], &error)) << error;
  const warmstart::petsc::GuessCounters accepted =
      solve({.type = warmstart::petsc::GuessType::kLearned}, &learned_iterations);
  EXPECT_EQ(accepted.num_rejected_guesses, 0) << accepted.last_error;
  EXPECT_EQ(learned->statistics().num_inferences, 1);
  VecDestroy(&x);
  VecDestroy(&b);
  MatDestroy(&a);
}

TEST(RodPetscLearnedGuessTest, BadInputIsRefusedWithItsProblemNamed) {
  const RodModel model = HeldOutNet();
  std::string error;
  RodNetwork network = LoadShipped("net.json");
  ASSERT_NE(network.network, nullptr);
  RodPetscGuessOptions options;
  options.halo_depth = -2;
  EXPECT_EQ(RodPetscLearnedGuess::Create(PETSC_COMM_WORLD, network, model, options, &error), nullptr);
  EXPECT_NE(error.find("halo_depth: value -2 is out of range"), std::string::npos) << error;
  EXPECT_EQ(RodPetscLearnedGuess::Create(PETSC_COMM_WORLD, {}, model, {}, &error), nullptr);
  EXPECT_NE(error.find("no network"), std::string::npos) << error;
  // A multilevel network pools over the whole graph: no halo reproduces it.
  gnn::GraphNetworkConfig multilevel = network.network->config();
  multilevel.max_num_levels = 2;
  const RodNetwork pooled{std::make_shared<const gnn::GraphNetwork>(
                              gnn::GraphNetwork::CreateRandom(multilevel, 3)),
                          network.encoding};
  EXPECT_EQ(RodPetscLearnedGuess::Create(PETSC_COMM_WORLD, pooled, model, {}, &error), nullptr);
  EXPECT_NE(error.find("multilevel (max_num_levels 2)"), std::string::npos) << error;
  // A network that does not fit its encoding.
  const RodNetwork misfit{RandomNetwork(RodEncoding::Paper()).network, network.encoding};
  EXPECT_EQ(RodPetscLearnedGuess::Create(PETSC_COMM_WORLD, misfit, model, {}, &error), nullptr);
  EXPECT_NE(error.find("edge_input_size is 5, the encoding needs 11"), std::string::npos) << error;

  auto guess = RodPetscLearnedGuess::Create(PETSC_COMM_WORLD, network, model, {}, &error);
  ASSERT_NE(guess, nullptr) << error;
  EXPECT_FALSE(guess->SetOwnedState({Vector3::Zero()}, {Quaternion::Identity()}, &error));
  EXPECT_NE(error.find("SetOwnedState: 1 positions and 1 orientations given, this rank owns"),
            std::string::npos)
      << error;
  ASSERT_TRUE(guess->SetOwnedStateFrom(MakeInitialState(model), &error)) << error;
  // A system of another size than the model's joints (e.g. with contact rows).
  const PetscInt joint_rows = 6 * model.num_joints();
  auto try_layout = [&](PetscInt local_rows, PetscInt global_rows) {
    Vec b = nullptr;
    VecCreateMPI(PETSC_COMM_WORLD, local_rows, global_rows, &b);
    VecSet(b, 1.0);
    LocalRows rows{PETSC_COMM_WORLD, nullptr, 0, 0, global_rows, nullptr};
    PetscInt end = 0;
    VecGetOwnershipRange(b, &rows.first_row, &end);
    rows.num_local_rows = end - rows.first_row;
    VecGetArrayRead(b, &rows.rhs);
    std::vector<PetscScalar> out(rows.num_local_rows, 0.0);
    std::string message;
    const bool ok = guess->FormGuess(rows, out.data(), &message);
    VecRestoreArrayRead(b, &rows.rhs);
    VecDestroy(&b);
    EXPECT_FALSE(ok);
    return message;
  };
  error = try_layout(PETSC_DECIDE, joint_rows + 3);
  EXPECT_NE(error.find("the system has " + std::to_string(joint_rows + 3) + " rows, the rod model " +
                       std::to_string(model.num_joints()) + " joints"),
            std::string::npos)
      << error;
  if (Size() == 2) {
    // Rank 0 gets three rows more than half: both ranks' rows split a joint.
    const PetscInt half = 6 * (model.num_joints() / 2) + 3;
    error = try_layout(Rank() == 0 ? half : joint_rows - half, joint_rows);
    EXPECT_NE(error.find("which split a joint's 6 rows"), std::string::npos) << error;
  }
  EXPECT_EQ(guess->statistics().num_failures, Size() == 2 ? 2 : 1);
}

}  // namespace
}  // namespace rod
