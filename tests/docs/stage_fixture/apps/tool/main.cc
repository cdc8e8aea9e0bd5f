#include <cstdio>

#include "other/other.h"
#include "top/top.h"

int main() { return Top() + Other() > 0 ? 0 : 1; }
