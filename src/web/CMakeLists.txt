# The training view (issue 6): the HTTP/WebSocket server library (af_web) and the page's assets,
# built with npm from web/ into <build>/web-dist (target web_assets).
find_package(Boost 1.74 REQUIRED)

af_module(web SOURCES protocol.cpp static_files.cpp server.cpp
          DEPS nlohmann_json::nlohmann_json Boost::headers Threads::Threads)
set(AF_WEB_DIST ${CMAKE_BINARY_DIR}/web-dist CACHE INTERNAL "training view assets")
target_compile_definitions(af_web PRIVATE AF_WEB_DIST_DIR="${AF_WEB_DIST}")

# page assets: web/ is copied into <build>/web-src so that every build folder has its own
# node_modules (npm ci) and the source tree stays clean; `npm run build` bundles with esbuild
option(AF_BUILD_WEB "Build the training view's assets with npm" ON)
find_program(AF_NPM npm)
if(AF_BUILD_WEB AND NOT AF_NPM)
  message(WARNING "npm not found: the training view's assets (target web_assets) are not built")
endif()
if(AF_BUILD_WEB AND AF_NPM)
  set(web_src ${PROJECT_SOURCE_DIR}/web)
  set(web_work ${CMAKE_BINARY_DIR}/web-src)
  set(AF_WEB_NODE_MODULES ${web_work}/node_modules CACHE INTERNAL "training view node_modules")
  set(web_files build.mjs src/index.html src/favicon.svg src/style.css src/main.js
                src/protocol.js src/scene3d.js src/fluoro.js src/plots.js src/format.js
                src/geometry.js src/patient.js src/contrast.js src/dose.js)
  set(web_deps "")
  foreach(f ${web_files})
    list(APPEND web_deps ${web_src}/${f})
  endforeach()
  add_custom_command(
    OUTPUT ${web_work}/npm-ci.stamp
    COMMAND ${CMAKE_COMMAND} -E make_directory ${web_work}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${web_src}/package.json
            ${web_src}/package-lock.json ${web_work}/
    COMMAND ${AF_NPM} ci --prefer-offline --no-audit --no-fund --loglevel=error
    COMMAND ${CMAKE_COMMAND} -E touch ${web_work}/npm-ci.stamp
    WORKING_DIRECTORY ${web_work}
    DEPENDS ${web_src}/package.json ${web_src}/package-lock.json
    COMMENT "npm ci: training view dependencies (three, uplot, esbuild, playwright-core)"
    VERBATIM)
  add_custom_command(
    OUTPUT ${web_work}/build.stamp
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${web_src}/src ${web_work}/src
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${web_src}/build.mjs ${web_work}/
    COMMAND ${AF_NPM} run build --silent -- --outdir ${AF_WEB_DIST}
    COMMAND ${CMAKE_COMMAND} -E touch ${web_work}/build.stamp
    WORKING_DIRECTORY ${web_work}
    DEPENDS ${web_work}/npm-ci.stamp ${web_deps}
    COMMENT "npm run build: training view -> ${AF_WEB_DIST}"
    VERBATIM)
  add_custom_target(web_assets ALL DEPENDS ${web_work}/build.stamp)
endif()
