af_test(calib_test SOURCES calibrate_test.cpp report_test.cpp run_test.cpp DEPS af_calib)
