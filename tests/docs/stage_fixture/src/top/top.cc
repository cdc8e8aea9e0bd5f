// Includes low through mid's public link (transitive).
#include "top/top.h"

#include "low/low.h"
#include "mid/mid.h"

int Top() { return Mid() + Low(); }
