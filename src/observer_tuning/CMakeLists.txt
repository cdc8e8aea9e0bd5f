# Offline part of the observer stage: encoder model, test motions, evaluation metrics and the NLopt
# tuner behind `vsds meso tune|evaluate`. Kept apart from src/observer so that the runtime, which
# links vsds::observer, never links NLopt.
vsds_add_library(observer_tuning
  SOURCES encoder.cc motions.cc evaluation.cc tuner.cc
  DEPS vsds::observer vsds::common
  PRIVATE_DEPS NLopt::nlopt)
