#include "other/other.h"

#include "low/low.h"

int Other() { return Low(); }
