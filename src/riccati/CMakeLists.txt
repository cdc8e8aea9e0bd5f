# Public headers: riccati.h (the CARE/DARE solver), riccati_io.h (the `vsds riccati` files). The
# files under internal/ are the solver's implementation (namespace vsds::riccati::internal), for
# this stage and its tests only. Below identification and synthesis: both solve Riccati equations.
vsds_add_library(riccati
  SOURCES riccati.cc riccati_io.cc internal/bartels_stewart.cc internal/condition.cc
          internal/double_double.cc internal/lapack.cc internal/newton.cc internal/numeric_text.cc
          internal/problem_checks.cc internal/residuals.cc internal/schur_solve.cc
  DEPS vsds::common
  PRIVATE_DEPS vsds::lapacke)
