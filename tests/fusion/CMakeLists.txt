af_test(fusion_test SOURCES fusion_test.cpp DEPS af_fusion)
