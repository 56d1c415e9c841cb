af_test(sim_rod_test SOURCES rod_mechanics_test.cpp DEPS af_sim)
af_test(sim_contact_test SOURCES contact_test.cpp DEPS af_sim af_vessel)
af_test(sim_no_allocation_test SOURCES no_allocation_test.cpp ../common/alloc_counter.cpp DEPS af_sim af_vessel)
