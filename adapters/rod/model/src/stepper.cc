// The stage times of a step (see stepper.h).
#include "rod/stepper.h"

namespace rod {

double StageSeconds::Total() const {
  return predict + detect + assemble + guess + solve + contact_projection + velocity +
         post_stabilize + measure;
}

void StageSeconds::Add(const StageSeconds& other) {
  predict += other.predict;
  detect += other.detect;
  assemble += other.assemble;
  guess += other.guess;
  solve += other.solve;
  contact_projection += other.contact_projection;
  velocity += other.velocity;
  post_stabilize += other.post_stabilize;
  measure += other.measure;
}

}  // namespace rod
