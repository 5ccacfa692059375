// Violates the stage order: solve may not include learning.
#include "rod/rod_model.h"
#include "rod/rod_learned_warm_start.h"
