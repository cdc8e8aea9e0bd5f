#include "other/other.h"

int main() { return Other() == 1 ? 0 : 1; }
