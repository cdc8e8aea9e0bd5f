fixture_stage(top DEPS fx::mid)
