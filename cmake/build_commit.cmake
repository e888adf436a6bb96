# Writes OUTPUT, a C++ source defining hyperx::cli::build_commit: the commit of SOURCE_DIR that
# the programs are built from (`git rev-parse`, 12 digits), with "-dirty" when tracked files
# differ from it, or "unknown" outside a git checkout. Run at every build; the file is rewritten
# only when the text changes, so a build after a commit recompiles this one small file.
#   cmake -DSOURCE_DIR=<tree> -DOUTPUT=<file.cpp> -P build_commit.cmake
set(commit "unknown")
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${SOURCE_DIR}" rev-parse --short=12 HEAD
    OUTPUT_VARIABLE head OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE failed ERROR_QUIET)
  if(NOT failed AND head)
    set(commit "${head}")
    execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${SOURCE_DIR}" status --porcelain
      --untracked-files=no OUTPUT_VARIABLE changes RESULT_VARIABLE failed ERROR_QUIET)
    if(NOT failed AND changes)
      string(APPEND commit "-dirty")
    endif()
  endif()
endif()
set(text "// Made by cmake/build_commit.cmake at build time: the commit the programs are built from.
namespace hyperx::cli {
extern const char* const build_commit;
const char* const build_commit = \"${commit}\";
}  // namespace hyperx::cli
")
set(old "")
if(EXISTS "${OUTPUT}")
  file(READ "${OUTPUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUTPUT}" "${text}")
endif()
