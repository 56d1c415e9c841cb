af_test(vessel_test SOURCES centerline_test.cpp tube_lumen_test.cpp bend_lumen_test.cpp phantoms_test.cpp ../common/alloc_counter.cpp
        DEPS af_vessel)
