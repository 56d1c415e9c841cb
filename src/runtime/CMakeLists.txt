# Runtime: the haptic session (loop, safety, snapshot, commands), the recorder and replay.
# docs/runtime.md.
af_module(runtime SOURCES safety.cpp telemetry.cpp task.cpp scene.cpp recording.cpp replay.cpp session.cpp
          instrument_set.cpp
          rt_thread.cpp
          DEPS af_device af_io af_sim ZLIB::ZLIB Threads::Threads)
