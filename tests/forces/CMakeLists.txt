af_test(forces_test SOURCES forces_test.cpp DEPS af_forces)
