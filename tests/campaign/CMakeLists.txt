# Issue 15: the campaign tools (vsds sweep, vsds fidelity) against closed forms and known laws.
vsds_add_test(campaign_test
  SOURCES campaign_test.cc
  DEPS vsds::campaign vsds::analysis vsds::sim
  TIMEOUT 600)
