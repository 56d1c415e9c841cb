af_test(instrument_test SOURCES instrument_test.cpp DEPS af_instrument)
