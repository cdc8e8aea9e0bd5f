#pragma once
int Other();
