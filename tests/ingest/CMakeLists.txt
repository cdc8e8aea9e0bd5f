vsds_add_test(ingest_test SOURCES ingest_test.cc DEPS vsds::ingest MATIO::matio)
