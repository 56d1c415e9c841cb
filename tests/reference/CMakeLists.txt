af_test(reference_test SOURCES reference_test.cpp DEPS af_reference af_sim af_vessel af_io
        TIMEOUT 300)
