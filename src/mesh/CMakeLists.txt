af_module(mesh SOURCES mesh_vessel.cpp DEPS nlohmann_json::nlohmann_json)
