// Violates the generic layer: warmstart may not include gnn.
#include "gnn/graph.h"
