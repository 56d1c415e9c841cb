af_test(reference_test SOURCES reference_test.cpp DEPS af_reference af_sim af_vessel af_io
        TIMEOUT 300)
# measurement tool, not a test: per-element wall forces of both engines on one frame
add_executable(reference_contact_probe contact_probe.cpp)
target_link_libraries(reference_contact_probe PRIVATE af_options af_reference af_sim af_vessel af_io)
target_compile_definitions(reference_contact_probe PRIVATE AF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
