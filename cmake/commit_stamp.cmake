# Run at every build (the cardiobo_commit_stamp target): writes OUTPUT with source_commit()
# returning `git describe --always --dirty` of SOURCE_DIR, or "unknown" outside a git checkout,
# and rewrites it only when the commit changed, so an unchanged tree relinks nothing.
execute_process(COMMAND git -C "${SOURCE_DIR}" describe --always --dirty --abbrev=12
                OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE failed)
if(failed OR commit STREQUAL "")
  set(commit "unknown")
endif()
set(text "// Generated at build time by cmake/commit_stamp.cmake.\n#include \"cardiobo/support/version.hpp\"\n\nconst char* cardiobo::source_commit() { return \"${commit}\"; }\n")
if(EXISTS "${OUTPUT}")
  file(READ "${OUTPUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUTPUT}" "${text}")
endif()
