// The one timer of the library's stages: adds the wall time of its scope to an accumulator.
#pragma once

#include <chrono>

namespace warmstart {

/// Adds the seconds between construction and destruction to *seconds (not owned; must outlive
/// the timer). Steady clock: unaffected by changes of the system time.
class ScopedTimer {
 public:
  explicit ScopedTimer(double* seconds)
      : seconds_(seconds), start_(std::chrono::steady_clock::now()) {}
  ~ScopedTimer() {
    *seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  double* seconds_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace warmstart
