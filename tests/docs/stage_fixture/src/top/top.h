#pragma once
int Top();
