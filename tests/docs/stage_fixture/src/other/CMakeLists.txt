fixture_stage(other PRIVATE_DEPS fx::low)
