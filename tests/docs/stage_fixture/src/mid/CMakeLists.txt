fixture_stage(mid DEPS fx::low)
