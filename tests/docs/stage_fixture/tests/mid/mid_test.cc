// A test may include its own stage's internal headers.
#include "mid/mid.h"

#include "mid/internal/detail.h"

int main() { return Mid() == 1 + Detail() ? 0 : 1; }
