#pragma once
inline int Detail() { return 2; }
