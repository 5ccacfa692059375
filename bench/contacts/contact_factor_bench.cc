// The exact solvers on the coupled contact systems of a scene: runs the scene with its own
// solver, keeps the last system with contact rows of every K-th step (S of the joints and the
// active contact rows, with its layout: one 6-row block per joint, one 1-row block per contact
// row), then factorises each kept system with every exact solver, so that all of them are timed
// on the same matrices (a run with another solver would follow another trajectory). Prints one
// Markdown table (docs/contacts.md, "The block Cholesky for contact rows").
//
// Usage: contact_factor_bench --scene S.json [--steps N] [--every K] [--repeats R]
//   N: steps to run (default: the scene's), K: keep every K-th step (default 5), R: timed
//   factorisations per system and solver (default 3; the median is taken).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rod/rod_state.h"
#include "rod/scene.h"
#include "rod/scene_stepper.h"
#include "warmstart/block_cholesky_solver.h"
#include "warmstart/cholmod_solver.h"

namespace {

// A kept system: its CSR matrix and its layout.
class KeptSystem final : public warmstart::LinearOperator {
 public:
  KeptSystem(const warmstart::SparseMatrix& matrix, const warmstart::UnknownLayout& layout)
      : matrix_(matrix), layout_(layout) {}
  int rows() const override { return static_cast<int>(matrix_.rows()); }
  int cols() const override { return static_cast<int>(matrix_.cols()); }
  void Apply(const Eigen::Ref<const warmstart::Vector>& x,
             Eigen::Ref<warmstart::Vector> y) const override {
    y.noalias() = matrix_ * x;
  }
  const warmstart::SparseMatrix* sparse_matrix() const override { return &matrix_; }
  const warmstart::UnknownLayout* layout() const override { return &layout_; }

 private:
  warmstart::SparseMatrix matrix_;
  warmstart::UnknownLayout layout_;
};

struct Candidate {
  std::string name;
  std::function<std::unique_ptr<warmstart::LinearSolver>()> make;
};

[[noreturn]] void Fail(const std::string& message) {
  std::fprintf(stderr, "contact_factor_bench: %s\n", message.c_str());
  std::exit(2);
}

int ParsePositive(const char* flag, const char* text) {
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || value < 1 || value > 100000000) {
    Fail(std::string(flag) + ": value '" + text + "' is not an integer in [1, 100000000]");
  }
  return static_cast<int>(value);
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path;
  int steps = -1, every = 5, repeats = 3;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (std::strcmp(argv[i], "--scene") == 0 && has_value) {
      scene_path = argv[++i];
    } else if (std::strcmp(argv[i], "--steps") == 0 && has_value) {
      steps = ParsePositive("--steps", argv[++i]);
    } else if (std::strcmp(argv[i], "--every") == 0 && has_value) {
      every = ParsePositive("--every", argv[++i]);
    } else if (std::strcmp(argv[i], "--repeats") == 0 && has_value) {
      repeats = ParsePositive("--repeats", argv[++i]);
    } else {
      Fail(std::string("unknown or incomplete flag '") + argv[i] +
           "' (usage: contact_factor_bench --scene S.json [--steps N] [--every K] [--repeats R])");
    }
  }
  if (scene_path.empty()) Fail("--scene is required");
  rod::Scene scene;
  std::string error;
  if (!rod::LoadSceneFile(scene_path, &scene, &error)) Fail(error);
  if (steps > 0) scene.num_steps = steps;
  rod::RodModel model;
  if (!rod::BuildSceneModel(scene, &model, &error)) Fail(scene_path + ": " + error);
  std::unique_ptr<rod::SceneStepper> stepper = rod::CreateStepper(scene, model, {}, &error);
  if (stepper == nullptr) Fail(scene_path + ": " + error);
  if (stepper->xpbd() == nullptr) Fail(scene_path + ": not an XPBD scene");
  rod::RodState state = rod::MakeInitialState(model);

  std::vector<std::unique_ptr<KeptSystem>> kept;
  const int joint_rows = 6 * model.num_joints();
  for (int step = 0; step < scene.num_steps; ++step) {
    stepper->Step(&state);
    if (step % every != 0) continue;
    const rod::ProjectionSystem* system = stepper->xpbd()->system();
    if (system == nullptr || system->rows() <= joint_rows || system->sparse_matrix() == nullptr ||
        system->layout() == nullptr) {
      continue;
    }
    kept.push_back(std::make_unique<KeptSystem>(*system->sparse_matrix(), *system->layout()));
  }
  if (kept.empty()) Fail(scene_path + ": no step kept a system with contact rows");

  const std::vector<Candidate> candidates = {
      {"block_cholesky (merged blocks)",
       [] {
         warmstart::BlockCholeskyOptions options;
         options.reuse_factorization = false;
         return std::make_unique<warmstart::BlockCholeskySolver>(options);
       }},
      {"block_cholesky (layout blocks, merge off)",
       [] {
         warmstart::BlockCholeskyOptions options;
         options.reuse_factorization = false;
         options.merge_alike_blocks = false;
         return std::make_unique<warmstart::BlockCholeskySolver>(options);
       }},
      {"cholmod simplicial",
       [] {
         warmstart::CholmodOptions options;
         options.factorization = warmstart::CholmodFactorization::kSimplicial;
         options.reuse_factorization = false;
         return std::make_unique<warmstart::CholmodSolver>(options);
       }},
      {"cholmod supernodal",
       [] {
         warmstart::CholmodOptions options;
         options.factorization = warmstart::CholmodFactorization::kSupernodal;
         options.reuse_factorization = false;
         return std::make_unique<warmstart::CholmodSolver>(options);
       }},
  };
  // The residual test of a direct solve here: the systems are ill-conditioned (the contact rows'
  // small regularisation), and every solver ends near 1e-8 relative on them.
  const warmstart::StoppingCriteria criteria{0, 1e-6, 0.0};
  double mean_rows = 0, mean_contact_rows = 0;
  for (const auto& system : kept) {
    mean_rows += system->rows();
    mean_contact_rows += system->rows() - joint_rows;
  }
  mean_rows /= kept.size();
  mean_contact_rows /= kept.size();
  std::printf("%s: %zu systems kept (one step in %d of %d), %d segments, %.0f rows on average "
              "(%.0f contact rows); median of %d factorisations per system and solver\n\n",
              scene_path.c_str(), kept.size(), every, scene.num_steps, model.num_segments(),
              mean_rows, mean_contact_rows, repeats);
  struct Row {
    double nonzeros = 0, analysis_ms = 0, factorization_ms = 0, worst_residual = 0;
    int failed = 0;
  };
  std::vector<Row> rows(candidates.size());
  // Solvers interleaved per system, so that a change of the machine's load falls on all alike.
  for (const auto& system : kept) {
    const warmstart::Vector rhs = warmstart::Vector::LinSpaced(system->rows(), -1.0, 1.0);
    for (std::size_t c = 0; c < candidates.size(); ++c) {
      Row& row = rows[c];
      std::unique_ptr<warmstart::LinearSolver> solver = candidates[c].make();
      std::vector<double> times;
      for (int r = 0; r < repeats; ++r) {
        warmstart::Vector x = warmstart::Vector::Zero(system->rows());
        const double before = solver->factorization()->factorization_seconds;
        const warmstart::SolveSummary summary = solver->Solve(*system, rhs, criteria, &x);
        if (!summary.IsConverged()) {
          if (row.failed++ == 0) {
            std::fprintf(stderr, "%s: %s\n", candidates[c].name.c_str(),
                         summary.BriefReport().c_str());
          }
        }
        row.worst_residual =
            std::max(row.worst_residual, summary.final_residual_norm / rhs.norm());
        times.push_back(solver->factorization()->factorization_seconds - before);
      }
      std::sort(times.begin(), times.end());
      row.factorization_ms += 1e3 * times[times.size() / 2] / kept.size();
      row.analysis_ms += 1e3 * solver->factorization()->analysis_seconds / kept.size();
      row.nonzeros += solver->factorization()->factor_nonzeros / kept.size();
    }
  }
  const double reference_ms = rows[2].factorization_ms;  // simplicial CHOLMOD
  std::printf("| solver | factor non-zeros (mean) | analysis ms / system | factorisation ms / "
              "system | x simplicial CHOLMOD's time | worst relative residual | failed solves |\n"
              "|---|---:|---:|---:|---:|---:|---:|\n");
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    std::printf("| %s | %.0f | %.3f | %.3f | %.2f | %.1e | %d |\n", candidates[c].name.c_str(),
                rows[c].nonzeros, rows[c].analysis_ms, rows[c].factorization_ms,
                rows[c].factorization_ms / reference_ms, rows[c].worst_residual, rows[c].failed);
  }
  return 0;
}
