af_test(sim_rod_test SOURCES rod_mechanics_test.cpp DEPS af_sim)
