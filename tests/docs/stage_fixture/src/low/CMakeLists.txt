fixture_stage(low)
