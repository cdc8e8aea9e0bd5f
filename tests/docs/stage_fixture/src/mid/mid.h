#pragma once
int Mid();
