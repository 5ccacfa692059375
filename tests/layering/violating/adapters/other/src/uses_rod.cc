// Violates "adapters never include each other".
#include "rod/rod_model.h"
