af_test(fusion_test SOURCES fusion_test.cpp DEPS af_fusion)
af_test(fusion_hand_force_test SOURCES hand_force_test.cpp DEPS af_fusion af_sim af_io TIMEOUT 120)
