# Issue 15: the campaign tools (vsds sweep, vsds fidelity) against closed forms and known laws.
vsds_add_test(campaign_test
  SOURCES campaign_test.cc
  DEPS vsds::campaign vsds::analysis vsds::sim
  TIMEOUT 600)
# Issue 15: the friction estimate from a run log against the simulated rig's true friction.
vsds_add_test(campaign_friction_test
  SOURCES friction_test.cc
  DEPS vsds::campaign vsds::synthesis vsds::sim vsds::config)
# Issue 14: the campaign's JSON readers beside their writers (realized springs, point figures).
vsds_add_test(campaign_json_test
  SOURCES campaign_json_test.cc
  DEPS vsds::campaign)
# Issue 15: the tracking NRMSE's split at the airfoil's band, against closed forms.
vsds_add_test(campaign_fidelity_test
  SOURCES fidelity_test.cc
  DEPS vsds::campaign)
