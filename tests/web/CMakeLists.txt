# the training view: protocol, asset resolution, the server over real sockets, and the
# end-to-end browser test (Debian chromium driven by playwright-core)
af_test(web_test SOURCES protocol_test.cpp protocol_set_test.cpp static_files_test.cpp server_test.cpp
        DEPS af_web TIMEOUT 120)
add_executable(web_demo web_demo.cpp)
target_link_libraries(web_demo PRIVATE af_options af_web)

# end-to-end: chromium + playwright-core against `angioforce run` (or web_demo until `run`
# exists); exit code 77 = skipped (chromium or the npm packages missing)
find_program(AF_NODE node)

# the page's logic that needs no browser (contrast transport, dose accounting): node --test
if(AF_NODE)
  add_test(NAME web_page_js
           COMMAND ${AF_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/contrast_test.mjs
                   ${CMAKE_CURRENT_SOURCE_DIR}/dose_test.mjs)
  set_tests_properties(web_page_js PROPERTIES TIMEOUT 120)
endif()
# the task panel's helpers and the page's metrics downloads, in node without a browser
if(AF_NODE)
  add_test(NAME web_task_js COMMAND ${AF_NODE} --no-warnings ${CMAKE_CURRENT_SOURCE_DIR}/task_unit.mjs)
endif()
if(AF_NODE AND TARGET web_assets)
  add_test(NAME web_e2e
           COMMAND ${AF_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/e2e.mjs
                   --angioforce $<TARGET_FILE:angioforce> --demo $<TARGET_FILE:web_demo>
                   --web-dir ${AF_WEB_DIST} --out ${CMAKE_BINARY_DIR}/web-e2e)
  set_tests_properties(web_e2e PROPERTIES
    ENVIRONMENT "AF_WEB_NODE_MODULES=${AF_WEB_NODE_MODULES}"
    SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS e2e
    # alone: a browser beside two CPU-bound tests on 2 cores misses its screenshot timeouts
    RUN_SERIAL TRUE)
  # an instrument set (a catheter over a wire): both driven from the keys, both drawn
  add_test(NAME web_e2e_coaxial
           COMMAND ${AF_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/e2e_coaxial.mjs
                   --angioforce $<TARGET_FILE:angioforce>
                   --scenario ${PROJECT_SOURCE_DIR}/scenarios/arch-cobra-over-wire.json
                   --web-dir ${AF_WEB_DIST} --out ${CMAKE_BINARY_DIR}/web-e2e-coaxial)
  set_tests_properties(web_e2e_coaxial PROPERTIES
    ENVIRONMENT "AF_WEB_NODE_MODULES=${AF_WEB_NODE_MODULES}"
    SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS e2e RUN_SERIAL TRUE)
endif()

# clients that never read, against a real haptic session (the haptic loop is not held up)
af_test(web_slow_client_test SOURCES slow_client_test.cpp DEPS af_web af_runtime af_io
        TIMEOUT 120)
