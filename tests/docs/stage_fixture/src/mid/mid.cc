#include "mid/mid.h"

#include "low/low.h"
#include "mid/internal/detail.h"

int Mid() { return Low() + Detail(); }
