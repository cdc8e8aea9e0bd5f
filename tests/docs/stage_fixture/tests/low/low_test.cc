#include "low/low.h"

int main() { return Low() == 1 ? 0 : 1; }
