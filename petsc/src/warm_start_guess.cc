// The KSPGuess type "warmstart": the library's classical, recycled and learned guesses on
// distributed Vec and Mat, behind the library's safeguard (see warm_start_guess.h).
#include "warmstart_petsc/warm_start_guess.h"

#include <petsc/private/kspimpl.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <memory>
#include <sstream>
#include <vector>

#include "internal/distributed_span.h"
#include "warmstart/solve_summary.h"
#include "warmstart/warm_start.h"

namespace warmstart::petsc {
namespace {

constexpr int kMaxHistorySize = 64;
constexpr int kMaxHarvestSize = 256;

const std::vector<GuessType>& AllGuessTypes() {
  static const std::vector<GuessType> types = {GuessType::kZero,       GuessType::kPrevious,
                                               GuessType::kExtrapolation, GuessType::kProjection,
                                               GuessType::kRecycled,   GuessType::kLearned};
  return types;
}

std::string AllowedTypes() {
  std::string list;
  for (GuessType type : AllGuessTypes()) list += (list.empty() ? "" : ", ") + std::string(GuessTypeToString(type));
  return list;
}

// The [min, max] history size of a type; {0, 0} for types without a history option.
std::pair<int, int> HistoryRange(GuessType type) {
  switch (type) {
    case GuessType::kExtrapolation: return {2, 3};
    case GuessType::kProjection:
    case GuessType::kRecycled: return {1, kMaxHistorySize};
    default: return {0, 0};
  }
}

// The iterate differences of the running solve, recorded by a KSP monitor for the recycled type.
// Owned jointly by the guess and the monitor (which PETSc destroys with the KSP, possibly after the
// guess was replaced): `active` goes false when the guess is destroyed.
struct DirectionRecorder {
  bool active = true;
  bool recording = false;
  int capacity = 0;
  int num_recorded = 0;
  Vec previous_iterate = nullptr;
  std::vector<Vec> directions;
  ~DirectionRecorder() { Clear(); }
  void Clear() {
    VecDestroy(&previous_iterate);
    for (Vec& v : directions) VecDestroy(&v);
    directions.clear();
    num_recorded = 0;
  }
};

struct GuessData {
  GuessOptions options;
  LearnedGuessCallback learned;
  LearnedObserveCallback learned_observer;
  GuessCounters counters;
  // The layout the history belongs to: global and this rank's size.
  PetscInt global_size = -1, local_size = -1;
  std::deque<Vec> history;  // solutions, newest first
  std::vector<Vec> recycled;  // W, the Ritz vectors (recycled only)
  internal::AOrthonormalBasis basis;  // of the last Galerkin guess: U and A U
  Vec candidate = nullptr, work = nullptr;
  std::shared_ptr<DirectionRecorder> recorder;
  KSP monitored_ksp = nullptr;

  void DropHistory() {
    for (Vec& v : history) VecDestroy(&v);
    history.clear();
    for (Vec& v : recycled) VecDestroy(&v);
    recycled.clear();
    basis.Clear();
    if (recorder) recorder->Clear();
    counters.recycled_dimension = 0;
    counters.last_basis_size = 0;
  }
  void DropAll() {
    DropHistory();
    VecDestroy(&candidate);
    VecDestroy(&work);
    global_size = local_size = -1;
  }
  int Capacity() const {
    switch (options.type) {
      case GuessType::kPrevious:
      case GuessType::kRecycled: return 1;
      case GuessType::kExtrapolation:
      case GuessType::kProjection: return options.HistorySize();
      default: return 0;
    }
  }
};

GuessData* DataOf(KSPGuess guess) { return static_cast<GuessData*>(guess->data); }

PetscErrorCode CheckType(KSPGuess guess) {
  PetscBool match = PETSC_FALSE;
  PetscFunctionBeginUser;
  PetscCall(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(guess), kGuessTypeName, &match));
  PetscCheck(match, PetscObjectComm(reinterpret_cast<PetscObject>(guess)), PETSC_ERR_ARG_WRONG,
             "the KSPGuess is not of type \"%s\"", kGuessTypeName);
  PetscFunctionReturn(0);
}

// True on every rank if every local entry of `v` is finite on every rank.
PetscErrorCode AllFinite(Vec v, bool* finite) {
  const PetscScalar* values = nullptr;
  PetscInt n = 0;
  PetscFunctionBeginUser;
  PetscCall(VecGetLocalSize(v, &n));
  PetscCall(VecGetArrayRead(v, &values));
  int local = 1;
  for (PetscInt i = 0; i < n && local; ++i) local = std::isfinite(PetscRealPart(values[i])) ? 1 : 0;
  PetscCall(VecRestoreArrayRead(v, &values));
  int global = 0;
  PetscCallMPI(MPI_Allreduce(&local, &global, 1, MPI_INT, MPI_MIN, PetscObjectComm((PetscObject)v)));
  *finite = global == 1;
  PetscFunctionReturn(0);
}

// Drops the history when b's layout is not the history's (on any rank), and allocates the
// workspaces for b's layout.
PetscErrorCode FitLayout(GuessData* data, Vec b) {
  PetscInt global_size = 0, local_size = 0;
  PetscFunctionBeginUser;
  PetscCall(VecGetSize(b, &global_size));
  PetscCall(VecGetLocalSize(b, &local_size));
  int local_changed = (global_size != data->global_size || local_size != data->local_size) ? 1 : 0;
  int changed = 0;
  PetscCallMPI(MPI_Allreduce(&local_changed, &changed, 1, MPI_INT, MPI_MAX,
                             PetscObjectComm((PetscObject)b)));
  if (changed) {
    if (data->global_size >= 0) ++data->counters.num_history_drops;
    data->DropAll();
    data->global_size = global_size;
    data->local_size = local_size;
  }
  if (data->candidate == nullptr) PetscCall(VecDuplicate(b, &data->candidate));
  if (data->work == nullptr) PetscCall(VecDuplicate(b, &data->work));
  PetscFunctionReturn(0);
}

// The KSP monitor of the recycled type: keeps x_j - x_{j-1} for the first `capacity` iterations.
PetscErrorCode RecordIterate(KSP ksp, PetscInt iteration, PetscReal, void* context) {
  auto* recorder = static_cast<std::shared_ptr<DirectionRecorder>*>(context)->get();
  PetscFunctionBeginUser;
  if (!recorder->active || !recorder->recording) PetscFunctionReturn(0);
  Vec x = nullptr;
  PetscCall(KSPBuildSolution(ksp, nullptr, &x));
  if (iteration == 0 || recorder->previous_iterate == nullptr) {
    if (recorder->previous_iterate == nullptr) PetscCall(VecDuplicate(x, &recorder->previous_iterate));
    PetscCall(VecCopy(x, recorder->previous_iterate));
    PetscFunctionReturn(0);
  }
  if (recorder->num_recorded >= recorder->capacity) {
    recorder->recording = false;
    PetscFunctionReturn(0);
  }
  if (static_cast<int>(recorder->directions.size()) <= recorder->num_recorded) {
    Vec direction = nullptr;
    PetscCall(VecDuplicate(x, &direction));
    recorder->directions.push_back(direction);
  }
  PetscCall(VecWAXPY(recorder->directions[recorder->num_recorded], -1.0,
                     recorder->previous_iterate, x));
  PetscCall(VecCopy(x, recorder->previous_iterate));
  ++recorder->num_recorded;
  PetscFunctionReturn(0);
}

PetscErrorCode DestroyRecorderContext(void** context) {
  delete static_cast<std::shared_ptr<DirectionRecorder>*>(*context);
  *context = nullptr;
  return 0;
}

PetscErrorCode AttachRecorder(KSPGuess guess, GuessData* data) {
  PetscFunctionBeginUser;
  if (!data->recorder) data->recorder = std::make_shared<DirectionRecorder>();
  if (data->monitored_ksp != guess->ksp && guess->ksp != nullptr) {
    PetscCall(KSPMonitorSet(guess->ksp, RecordIterate,
                            new std::shared_ptr<DirectionRecorder>(data->recorder),
                            DestroyRecorderContext));
    data->monitored_ksp = guess->ksp;
  }
  data->recorder->capacity = data->options.HarvestSize();
  data->recorder->num_recorded = 0;
  data->recorder->recording = true;
  PetscFunctionReturn(0);
}

// Writes the raw guess into data->candidate; `known_energy` is set when the guess is a Galerkin
// projection (its energy and projection are both ||c||^2), `is_zero` when nothing was written.
PetscErrorCode FormRawGuess(KSPGuess guess, GuessData* data, Vec b, bool* is_zero,
                            double* known_energy, bool* failed) {
  Vec candidate = data->candidate;
  *is_zero = true;
  *known_energy = -1;
  *failed = false;
  PetscFunctionBeginUser;
  switch (data->options.type) {
    case GuessType::kZero: break;
    case GuessType::kPrevious:
      if (!data->history.empty()) {
        PetscCall(VecCopy(data->history.front(), candidate));
        *is_zero = false;
      }
      break;
    case GuessType::kExtrapolation: {
      // Polynomial extrapolation through the newest solutions at equal steps (as the library's
      // ExtrapolationWarmStart): the highest order the history allows.
      const int available = std::min<int>(data->history.size(), data->options.HistorySize());
      if (available == 0) break;
      static const PetscScalar kWeights[3][3] = {{1, 0, 0}, {2, -1, 0}, {3, -3, 1}};
      std::vector<Vec> vectors(data->history.begin(), data->history.begin() + available);
      PetscCall(VecSet(candidate, 0.0));
      PetscCall(VecMAXPY(candidate, available, kWeights[available - 1], vectors.data()));
      *is_zero = false;
      break;
    }
    case GuessType::kProjection:
    case GuessType::kRecycled: {
      std::vector<Vec> directions;
      if (data->options.type == GuessType::kRecycled) {
        directions = data->recycled;
        if (!data->history.empty()) directions.push_back(data->history.front());
      } else {
        directions.assign(data->history.begin(), data->history.end());
      }
      double energy = 0;
      PetscCall(internal::ProjectOntoSpan(guess->A, b, directions, &data->basis, candidate, &energy));
      data->counters.last_basis_size = data->basis.size;
      if (data->basis.size > 0) {
        *is_zero = false;
        *known_energy = energy;
      }
      break;
    }
    case GuessType::kLearned: {
      MPI_Comm comm = PetscObjectComm(reinterpret_cast<PetscObject>(guess));
      PetscCheck(static_cast<bool>(data->learned), comm, PETSC_ERR_ORDER,
                 "-ksp_guess_warmstart_type learned needs a callback: call "
                 "warmstart::petsc::SetLearnedGuessCallback before KSPSolve");
      LocalRows rows{comm, guess->A, 0, 0, 0, nullptr};
      PetscInt end = 0;
      PetscCall(VecGetOwnershipRange(b, &rows.first_row, &end));
      rows.num_local_rows = end - rows.first_row;
      PetscCall(VecGetSize(b, &rows.global_size));
      PetscScalar* values = nullptr;
      PetscCall(VecSet(candidate, 0.0));
      PetscCall(VecGetArrayRead(b, &rows.rhs));
      PetscCall(VecGetArray(candidate, &values));
      std::string error;
      const int local_ok = data->learned(rows, values, &error) ? 1 : 0;
      PetscCall(VecRestoreArray(candidate, &values));
      PetscCall(VecRestoreArrayRead(b, &rows.rhs));
      int ok = 0;
      PetscCallMPI(MPI_Allreduce(&local_ok, &ok, 1, MPI_INT, MPI_MIN, comm));
      if (!local_ok) data->counters.last_error = error;
      if (!ok) {
        *failed = true;
        if (local_ok) data->counters.last_error = "the learned guess failed on another rank";
      } else {
        *is_zero = false;
      }
      break;
    }
  }
  PetscFunctionReturn(0);
}

PetscErrorCode FormGuess(KSPGuess guess, Vec b, Vec x) {
  GuessData* data = DataOf(guess);
  PetscLogDouble start = 0, end = 0;
  PetscFunctionBeginUser;
  PetscCall(PetscTime(&start));
  ++data->counters.num_predictions;
  data->counters.last_scale = -1;
  data->counters.last_basis_size = 0;
  PetscCall(FitLayout(data, b));
  bool is_zero = true, failed = false;
  double known_energy = -1;
  PetscCall(FormRawGuess(guess, data, b, &is_zero, &known_energy, &failed));
  GuessStatus status = GuessStatus::kAccepted;
  double scale = -1;
  if (failed) {
    status = GuessStatus::kRejectedNonFinite;
  } else if (!is_zero) {
    bool finite = false;
    PetscCall(AllFinite(data->candidate, &finite));
    if (!finite) {
      status = GuessStatus::kRejectedNonFinite;
    } else if (known_energy >= 0) {
      // A Galerkin projection: x0'Ax0 = x0'b = ||c||^2, alpha = 1; the decision still applies.
      // c = 0 (b A-orthogonal to the span, e.g. b = 0) is the zero guess, not a rejection.
      status = DecideEnergyOptimalScale(known_energy, known_energy, known_energy == 0.0, &scale);
    } else if (data->options.energy_optimal_scaling) {
      PetscScalar products[2] = {0, 0};
      Vec against[2] = {data->work, b};
      PetscCall(MatMult(guess->A, data->candidate, data->work));
      PetscCall(VecMDot(data->candidate, 2, against, products));  // x0'Ax0, x0'b
      const double energy = PetscRealPart(products[0]);
      bool guess_is_zero = false;
      if (energy == 0.0) {
        PetscReal norm = 0;
        PetscCall(VecNorm(data->candidate, NORM_INFINITY, &norm));
        guess_is_zero = norm == 0.0;
      }
      status = DecideEnergyOptimalScale(energy, PetscRealPart(products[1]), guess_is_zero, &scale);
    }
  }
  if (IsRejected(status)) {
    ++data->counters.num_rejected_guesses;
  } else if (!is_zero) {
    // Only an informed guess touches x: untouched, KSP knows that it starts from zero.
    PetscCall(VecCopy(data->candidate, x));
    if (status == GuessStatus::kScaled && known_energy < 0) {
      PetscCall(VecScale(x, scale));
      ++data->counters.num_scaled_guesses;
      data->counters.last_scale = scale;
    }
  }
  if (data->options.type == GuessType::kRecycled) PetscCall(AttachRecorder(guess, data));
  PetscCall(PetscTime(&end));
  data->counters.guess_seconds += end - start;
  PetscFunctionReturn(0);
}

// Keeps the newest solution, reusing the oldest one's storage once the history is full.
PetscErrorCode PushSolution(GuessData* data, Vec x) {
  const int capacity = data->Capacity();
  PetscFunctionBeginUser;
  if (capacity == 0) PetscFunctionReturn(0);
  Vec slot = nullptr;
  if (static_cast<int>(data->history.size()) >= capacity) {
    slot = data->history.back();
    data->history.pop_back();
  } else {
    PetscCall(VecDuplicate(x, &slot));
  }
  PetscCall(VecCopy(x, slot));
  data->history.push_front(slot);
  PetscFunctionReturn(0);
}

PetscErrorCode Update(KSPGuess guess, Vec b, Vec x) {
  GuessData* data = DataOf(guess);
  PetscLogDouble start = 0, end = 0;
  PetscFunctionBeginUser;
  PetscCall(PetscTime(&start));
  if (data->recorder) data->recorder->recording = false;
  bool finite = false;
  PetscCall(AllFinite(x, &finite));
  PetscInt global_size = 0, local_size = 0;
  PetscCall(VecGetSize(x, &global_size));
  PetscCall(VecGetLocalSize(x, &local_size));
  int local_fits = (global_size == data->global_size && local_size == data->local_size) ? 1 : 0;
  int fits = 0;
  PetscCallMPI(MPI_Allreduce(&local_fits, &fits, 1, MPI_INT, MPI_MIN,
                             PetscObjectComm(reinterpret_cast<PetscObject>(guess))));
  if (!finite || !fits) {
    ++data->counters.num_ignored_observations;
  } else {
    if (data->options.type == GuessType::kRecycled && data->recorder) {
      // The Ritz vectors of A over span[U, recorded directions], with U the basis of this solve's
      // guess (A U known, the same A): the k lowest become the next W.
      std::vector<Vec> directions(data->recorder->directions.begin(),
                                  data->recorder->directions.begin() + data->recorder->num_recorded);
      PetscCall(internal::HarvestRitzVectors(guess->A, data->basis, directions,
                                             data->options.HistorySize(), &data->recycled));
      data->counters.recycled_dimension = static_cast<int>(data->recycled.size());
    }
    PetscCall(PushSolution(data, x));
    if (data->options.type == GuessType::kLearned && data->learned_observer) {
      LocalRows rows{PetscObjectComm(reinterpret_cast<PetscObject>(guess)), guess->A, 0, 0, 0,
                     nullptr};
      PetscInt end = 0;
      PetscCall(VecGetOwnershipRange(x, &rows.first_row, &end));
      rows.num_local_rows = end - rows.first_row;
      rows.global_size = global_size;
      const PetscScalar* solution = nullptr;
      PetscCall(VecGetArrayRead(b, &rows.rhs));
      PetscCall(VecGetArrayRead(x, &solution));
      data->learned_observer(rows, solution);
      PetscCall(VecRestoreArrayRead(x, &solution));
      PetscCall(VecRestoreArrayRead(b, &rows.rhs));
    }
  }
  PetscCall(PetscTime(&end));
  data->counters.guess_seconds += end - start;
  PetscFunctionReturn(0);
}

std::string OptionName(KSPGuess guess, const char* name) {
  const char* prefix = nullptr;
  PetscObjectGetOptionsPrefix(reinterpret_cast<PetscObject>(guess), &prefix);
  return std::string("-") + (prefix != nullptr ? prefix : "") + (name + 1);
}

PetscErrorCode SetFromOptions(KSPGuess guess) {
  GuessData* data = DataOf(guess);
  GuessOptions options = data->options;
  MPI_Comm comm = PetscObjectComm(reinterpret_cast<PetscObject>(guess));
  PetscObject object = reinterpret_cast<PetscObject>(guess);
  const char* prefix = nullptr;
  PetscFunctionBeginUser;
  PetscCall(PetscObjectGetOptionsPrefix(object, &prefix));
  char text[256] = "";
  PetscBool set = PETSC_FALSE;
  PetscCall(PetscOptionsGetString(object->options, prefix, "-ksp_guess_warmstart_type", text,
                                  sizeof(text), &set));
  if (set) {
    PetscCheck(ParseGuessType(text, &options.type), comm, PETSC_ERR_ARG_OUTOFRANGE,
               "%s: value \"%s\" is not allowed (allowed: %s)",
               OptionName(guess, "-ksp_guess_warmstart_type").c_str(), text, AllowedTypes().c_str());
  }
  PetscInt value = 0;
  PetscCall(PetscOptionsGetInt(object->options, prefix, "-ksp_guess_warmstart_history_size", &value, &set));
  if (set) options.history_size = static_cast<int>(value);
  PetscCall(PetscOptionsGetInt(object->options, prefix, "-ksp_guess_warmstart_harvest_size", &value, &set));
  if (set) options.harvest_size = static_cast<int>(value);
  PetscBool flag = PETSC_FALSE;
  PetscCall(PetscOptionsGetBool(object->options, prefix, "-ksp_guess_warmstart_energy_scaling", &flag, &set));
  if (set) options.energy_optimal_scaling = flag;
  PetscCall(PetscOptionsGetBool(object->options, prefix, "-ksp_guess_warmstart_reset_on_new_operator", &flag, &set));
  if (set) options.reset_on_new_operator = flag;
  std::string error;
  if (!options.IsValid(&error)) {
    // IsValid names the option without the prefix ("-ksp_guess_warmstart_..."): name it as the
    // user typed it.
    if (prefix != nullptr && error.rfind("-", 0) == 0) error = "-" + std::string(prefix) + error.substr(1);
    SETERRQ(comm, PETSC_ERR_ARG_OUTOFRANGE, "%s", error.c_str());
  }
  PetscCall(SetGuessOptions(guess, options));
  PetscFunctionReturn(0);
}

// PETSc calls this when the operator object or its state changed (KSPGuessSetUp) and on KSPReset.
PetscErrorCode OperatorChanged(KSPGuess guess) {
  GuessData* data = DataOf(guess);
  PetscFunctionBeginUser;
  if (data->options.reset_on_new_operator) {
    data->DropHistory();
    ++data->counters.num_history_drops;
  }
  PetscFunctionReturn(0);
}

PetscErrorCode View(KSPGuess guess, PetscViewer viewer) {
  GuessData* data = DataOf(guess);
  PetscBool ascii = PETSC_FALSE;
  PetscFunctionBeginUser;
  PetscCall(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(viewer), PETSCVIEWERASCII, &ascii));
  if (ascii) {
    const GuessCounters& c = data->counters;
    PetscCall(PetscViewerASCIIPrintf(
        viewer, "warmstart guess: %s, history %d%s, energy scaling %s; %d predictions, %d rejected, "
                "%d scaled, %d observations ignored, %g s\n",
        GuessTypeToString(data->options.type), data->options.HistorySize(),
        data->options.type == GuessType::kRecycled
            ? (", harvest " + std::to_string(data->options.HarvestSize())).c_str()
            : "",
        data->options.energy_optimal_scaling ? "on" : "off", c.num_predictions,
        c.num_rejected_guesses, c.num_scaled_guesses, c.num_ignored_observations,
        c.guess_seconds));
  }
  PetscFunctionReturn(0);
}

PetscErrorCode Destroy(KSPGuess guess) {
  GuessData* data = DataOf(guess);
  PetscFunctionBeginUser;
  if (data->recorder) data->recorder->active = false;
  data->DropAll();
  delete data;
  guess->data = nullptr;
  PetscFunctionReturn(0);
}

PetscErrorCode Create(KSPGuess guess) {
  PetscFunctionBeginUser;
  guess->data = new GuessData();
  guess->ops->formguess = FormGuess;
  guess->ops->update = Update;
  guess->ops->setfromoptions = SetFromOptions;
  guess->ops->reset = OperatorChanged;
  guess->ops->view = View;
  guess->ops->destroy = Destroy;
  guess->ops->setup = nullptr;
  guess->ops->settolerance = nullptr;
  PetscFunctionReturn(0);
}

}  // namespace

const char* GuessTypeToString(GuessType type) {
  switch (type) {
    case GuessType::kZero: return "zero";
    case GuessType::kPrevious: return "previous";
    case GuessType::kExtrapolation: return "extrapolation";
    case GuessType::kProjection: return "projection";
    case GuessType::kRecycled: return "recycled";
    case GuessType::kLearned: return "learned";
  }
  return "unknown";
}

bool ParseGuessType(const std::string& name, GuessType* type) {
  for (GuessType candidate : AllGuessTypes()) {
    if (name == GuessTypeToString(candidate)) {
      *type = candidate;
      return true;
    }
  }
  return false;
}

int GuessOptions::HistorySize() const {
  if (history_size >= 0) return history_size;
  switch (type) {
    case GuessType::kExtrapolation: return 2;
    case GuessType::kProjection: return 4;
    case GuessType::kRecycled: return 8;
    case GuessType::kPrevious: return 1;
    default: return 0;
  }
}

int GuessOptions::HarvestSize() const { return harvest_size >= 0 ? harvest_size : 2 * HistorySize(); }

bool GuessOptions::IsValid(std::string* error) const {
  const auto [low, high] = HistoryRange(type);
  if (history_size != -1 && high > 0 && (history_size < low || history_size > high)) {
    std::ostringstream out;
    out << "-ksp_guess_warmstart_history_size: value " << history_size << " is out of range (["
        << low << ", " << high << "] for " << GuessTypeToString(type) << ", an integer)";
    if (error != nullptr) *error = out.str();
    return false;
  }
  if (harvest_size != -1 && (harvest_size < 1 || harvest_size > kMaxHarvestSize)) {
    std::ostringstream out;
    out << "-ksp_guess_warmstart_harvest_size: value " << harvest_size << " is out of range ([1, "
        << kMaxHarvestSize << "], an integer)";
    if (error != nullptr) *error = out.str();
    return false;
  }
  return true;
}

PetscErrorCode RegisterWarmStartGuess() {
  static bool registered = false;
  PetscFunctionBeginUser;
  if (!registered) {
    PetscCall(KSPGuessRegister(kGuessTypeName, Create));
    registered = true;
  }
  PetscFunctionReturn(0);
}

PetscErrorCode SetGuessOptions(KSPGuess guess, const GuessOptions& options) {
  PetscFunctionBeginUser;
  PetscCall(CheckType(guess));
  std::string error;
  PetscCheck(options.IsValid(&error), PetscObjectComm(reinterpret_cast<PetscObject>(guess)),
             PETSC_ERR_ARG_OUTOFRANGE, "%s", error.c_str());
  GuessData* data = DataOf(guess);
  if (options.type != data->options.type || options.HistorySize() != data->options.HistorySize()) {
    data->DropHistory();
  }
  data->options = options;
  PetscFunctionReturn(0);
}

PetscErrorCode GetGuessOptions(KSPGuess guess, GuessOptions* options) {
  PetscFunctionBeginUser;
  PetscCall(CheckType(guess));
  *options = DataOf(guess)->options;
  PetscFunctionReturn(0);
}

PetscErrorCode SetLearnedGuessCallback(KSPGuess guess, LearnedGuessCallback callback) {
  PetscFunctionBeginUser;
  PetscCall(CheckType(guess));
  DataOf(guess)->learned = std::move(callback);
  PetscFunctionReturn(0);
}

PetscErrorCode SetLearnedObserveCallback(KSPGuess guess, LearnedObserveCallback callback) {
  PetscFunctionBeginUser;
  PetscCall(CheckType(guess));
  DataOf(guess)->learned_observer = std::move(callback);
  PetscFunctionReturn(0);
}

PetscErrorCode GetGuessCounters(KSPGuess guess, GuessCounters* counters) {
  PetscFunctionBeginUser;
  PetscCall(CheckType(guess));
  *counters = DataOf(guess)->counters;
  PetscFunctionReturn(0);
}

PetscErrorCode ResetGuess(KSPGuess guess) {
  PetscFunctionBeginUser;
  PetscCall(CheckType(guess));
  DataOf(guess)->DropAll();
  PetscFunctionReturn(0);
}

PetscErrorCode UseWarmStartGuess(KSP ksp, const GuessOptions& options, KSPGuess* guess) {
  PetscFunctionBeginUser;
  PetscCall(RegisterWarmStartGuess());
  PetscCall(KSPGetGuess(ksp, guess));
  PetscCall(KSPGuessSetType(*guess, kGuessTypeName));
  PetscCall(SetGuessOptions(*guess, options));
  PetscFunctionReturn(0);
}

}  // namespace warmstart::petsc
