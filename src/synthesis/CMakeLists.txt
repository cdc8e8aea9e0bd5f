# Public headers: riccati.h, riccati_io.h, uie_lqg.h, design.h, synthesis_report.h, rejection.h. The files under
# internal/ are the Riccati solver's implementation (namespace vsds::synthesis::internal), for
# this stage and its tests only.
vsds_add_library(synthesis
  SOURCES riccati.cc riccati_io.cc uie_lqg.cc design.cc synthesis_report.cc restrain.cc
          vsds_loop.cc friction.cc
          rejection.cc internal/bartels_stewart.cc internal/condition.cc internal/double_double.cc
          internal/lapack.cc internal/newton.cc internal/numeric_text.cc
          internal/problem_checks.cc internal/residuals.cc internal/schur_solve.cc
  DEPS vsds::common vsds::config vsds::control vsds::observer vsds::analysis vsds::sim
  PRIVATE_DEPS vsds::lapacke)
