// The library's warm starts inside PETSc's KSP: a KSPGuess type "warmstart" (KSPGuessRegister)
// working on distributed Vec and Mat with PETSc's own distributed operations.
//
// Design note. PETSc calls a KSPGuess at two points of every KSPSolve: FormGuess(b, x) before the
// iteration and Update(b, x) after it; both run inside KSPSolve, so the time a guess costs is part
// of every KSPSolve timing. The guess types are the library's (classical_warm_starts.h,
// deflated_conjugate_gradient.h), rebuilt on Vec and Mat:
//   previous       x0 = the last solution;
//   extrapolation  2 x1 - x2 (history 2) or 3 x1 - 3 x2 + x3 (history 3);
//   projection     the A-orthogonal projection of A^-1 b onto the last k solutions, which are
//                  A-orthonormalised with the current A at every solve (k MatMults), so it stays
//                  valid when A changes from system to system (PETSc's fischer guess resets instead);
//   recycled       the same projection onto span[W, last solution], where W are k Ritz vectors of
//                  A harvested from the first search directions of each solve (the recycled Krylov
//                  space; a KSPGuess cannot deflate the iteration itself, so only the Galerkin start
//                  of deflated CG is available here: "init-CG");
//   learned        a callback that receives each rank's local rows of b and writes the rank's rows
//                  of the guess (the network runs per rank on its part and its halo).
// Every guess then passes the library's safeguard (DecideEnergyOptimalScale in warm_start.h):
// non-finite guesses are replaced by zero, and with energy scaling (the default) x0 is rescaled by
// alpha = x0'b / x0'Ax0, so that it is never worse than zero in the A-norm; a non-positive energy
// falls back to zero. A guess that falls back to zero leaves x untouched, so KSP knows it starts
// from zero (no extra MatMult for the initial residual). Galerkin guesses (projection, recycled)
// have alpha = 1 by construction; their energy is known from the coefficients without a MatMult.
//
// PETSc resets a KSPGuess when the operator object or its state changes (KSPGuessSetUp); the
// library's guesses are made for sequences whose operator changes, so this type keeps its history
// then (-ksp_guess_warmstart_reset_on_new_operator true restores PETSc's behaviour). A change of
// the global or local size always drops the history.
//
// Options (with the KSP's prefix):
//   -ksp_guess_type warmstart
//   -ksp_guess_warmstart_type zero|previous|extrapolation|projection|recycled|learned  (previous)
//   -ksp_guess_warmstart_history_size <n>  solutions kept (projection [1, 64], default 4;
//        extrapolation [2, 3], default 2) or Ritz vectors kept (recycled [1, 64], default 8)
//   -ksp_guess_warmstart_harvest_size <l>  search directions recorded per solve (recycled, [1, 256],
//        default 2 x history size)
//   -ksp_guess_warmstart_energy_scaling <bool>  (true)
//   -ksp_guess_warmstart_reset_on_new_operator <bool>  (false)
// A value out of range fails KSPSetFromOptions with PETSC_ERR_ARG_OUTOFRANGE and a message naming
// the option, the value and what is allowed.
#pragma once

#include <petscksp.h>

#include <functional>
#include <string>

namespace warmstart::petsc {

/// The name given to KSPGuessRegister ("-ksp_guess_type warmstart").
inline constexpr const char* kGuessTypeName = "warmstart";

/// Registers the type with KSPGuessRegister. Call after PetscInitialize and before
/// KSPSetFromOptions; calling it again does nothing.
PetscErrorCode RegisterWarmStartGuess();

enum class GuessType { kZero, kPrevious, kExtrapolation, kProjection, kRecycled, kLearned };

const char* GuessTypeToString(GuessType type);
/// Parses the names above; false if unknown.
bool ParseGuessType(const std::string& name, GuessType* type);

struct GuessOptions {
  GuessType type = GuessType::kPrevious;
  int history_size = -1;          ///< -1: the type's default (see the header comment).
  int harvest_size = -1;          ///< -1: 2 x the history size. Recycled only.
  bool energy_optimal_scaling = true;
  bool reset_on_new_operator = false;
  /// The resolved history size of `type` (the default when history_size is -1).
  int HistorySize() const;
  int HarvestSize() const;
  /// False with a message naming the option, the value and the allowed range.
  bool IsValid(std::string* error) const;
};

/// The rows of one rank, handed to a learned guess: `rhs` holds b[first_row, first_row +
/// num_local_rows) of a system of `global_size` rows whose operator is `op` (distributed over
/// `comm`; MatCreateSubMatrix or the Mat's local part give the halo).
struct LocalRows {
  MPI_Comm comm;
  Mat op;
  PetscInt first_row;
  PetscInt num_local_rows;
  PetscInt global_size;
  const PetscScalar* rhs;
};

/// Writes the rank's rows of the guess into `guess` (num_local_rows entries, zeroed on entry).
/// Returns false (with a message in `error`) if it cannot; the guess is then zero on every rank
/// (the failure is counted). Called on every rank of the KSP at once: it may communicate.
using LearnedGuessCallback =
    std::function<bool(const LocalRows& rows, PetscScalar* guess, std::string* error)>;

/// Receives the rank's rows of each usable solution (finite, of the layout of the last guess)
/// after a solve of the learned type, on every rank at once (it may communicate), e.g. for a
/// learned guess that predicts a correction to a guess formed from earlier solutions. `rows.rhs`
/// is that solve's b. The owner of the callbacks resets its own history (ResetGuess does not).
using LearnedObserveCallback =
    std::function<void(const LocalRows& rows, const PetscScalar* solution)>;

/// What the guess did so far (the same on every rank).
struct GuessCounters {
  int num_predictions = 0;
  int num_rejected_guesses = 0;   ///< replaced by zero (non-finite, non-positive energy, failure)
  int num_scaled_guesses = 0;
  int num_ignored_observations = 0;  ///< non-finite solutions not kept
  int num_history_drops = 0;      ///< sizes changed, reset, or operator change with the reset option
  int last_basis_size = 0;        ///< projection, recycled: directions used by the last guess
  int recycled_dimension = 0;     ///< recycled: Ritz vectors kept now
  double last_scale = -1;         ///< alpha of the last guess, -1 if not scaled
  double guess_seconds = 0;       ///< wall time in FormGuess and Update (rank 0's clock)
  std::string last_error;         ///< of the last failed learned guess
};

/// Sets the options of a KSPGuess of type "warmstart" (before its first solve, or between
/// solves: a change of type or history drops the history). PETSC_ERR_ARG_OUTOFRANGE with the
/// message of GuessOptions::IsValid for invalid options; PETSC_ERR_ARG_WRONG for another type.
PetscErrorCode SetGuessOptions(KSPGuess guess, const GuessOptions& options);
PetscErrorCode GetGuessOptions(KSPGuess guess, GuessOptions* options);
/// The callback of the "learned" type (a FormGuess without one fails with a clear error).
PetscErrorCode SetLearnedGuessCallback(KSPGuess guess, LearnedGuessCallback callback);
/// The optional observer of the "learned" type's solutions (see LearnedObserveCallback).
PetscErrorCode SetLearnedObserveCallback(KSPGuess guess, LearnedObserveCallback callback);
PetscErrorCode GetGuessCounters(KSPGuess guess, GuessCounters* counters);
/// Forgets every solution and the recycled space (a new sequence).
PetscErrorCode ResetGuess(KSPGuess guess);

/// Convenience: sets the KSP's guess to a new "warmstart" guess with `options` (registering the
/// type if needed) and returns it in `guess` (owned by the KSP).
PetscErrorCode UseWarmStartGuess(KSP ksp, const GuessOptions& options, KSPGuess* guess);

}  // namespace warmstart::petsc
