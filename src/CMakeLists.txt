# Modules in dependency order (docs/architecture.md §1): math <- vessel, instrument <- forces, fusion <- sim
# <- io, mesh <- reference, calib, device, runtime <- web. output (how files are written) sits below
# every module that writes one.
add_subdirectory(output)
add_subdirectory(vessel)
add_subdirectory(instrument)
add_subdirectory(forces)
add_subdirectory(fusion)
add_subdirectory(sim)
add_subdirectory(mesh)
add_subdirectory(io)
add_subdirectory(reference)
add_subdirectory(calib)
add_subdirectory(device)
add_subdirectory(runtime)
add_subdirectory(web)
add_subdirectory(capi)
