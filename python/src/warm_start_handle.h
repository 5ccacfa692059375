// The Python side of a warm start: the library's WarmStart, the Python objects it must keep alive
// (members of a combination, callables) and the error a Python callback raised during a solve.
#pragma once

#include <exception>
#include <memory>
#include <mutex>
#include <vector>

#include <pybind11/pybind11.h>

#include "warmstart/warm_start.h"

namespace warmstart_python {

namespace py = pybind11;

/// The first exception a Python callback raised inside a C++ call (which must not throw through
/// the library), rethrown by the binding once the call has returned and the GIL is held.
class PendingError {
 public:
  /// Records the current exception if none is pending (call from a catch block).
  void Capture() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!error_) error_ = std::current_exception();
  }
  /// Rethrows and clears the pending exception, if any.
  void RethrowIfAny() {
    std::exception_ptr error;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      std::swap(error, error_);
    }
    if (error) std::rethrow_exception(error);
  }

 private:
  std::mutex mutex_;
  std::exception_ptr error_;
};

/// What a warmstart.WarmStart object holds. Solves lock `mutex` (after releasing the GIL), so one
/// warm start shared by threads sees one solve at a time.
struct WarmStartHandle {
  std::shared_ptr<warmstart::WarmStart> warm_start;
  /// The members of a combination (not owned by the library's combination, which holds
  /// pointers to them).
  std::vector<std::shared_ptr<WarmStartHandle>> members;
  /// Where Python callbacks of this warm start (a callable guess, a Python encoding) put the
  /// exception they raised.
  std::shared_ptr<PendingError> pending = std::make_shared<PendingError>();
  std::mutex mutex;

  /// Rethrows what a callback of this warm start or of a member raised in the last call.
  void RethrowPending() {
    pending->RethrowIfAny();
    for (const auto& member : members) member->RethrowPending();
  }
};

}  // namespace warmstart_python
