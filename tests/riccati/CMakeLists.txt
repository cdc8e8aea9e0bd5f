# The CARE/DARE solver against closed forms (CAREX/DAREX), random problems' residuals, its input
# and existence conditions, and `vsds riccati`.
vsds_add_test(riccati_test SOURCES riccati_test.cc DEPS vsds::riccati)
