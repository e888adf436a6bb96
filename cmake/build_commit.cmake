# Writes OUTPUT, a C++ source defining hyperx::cli::build_commit: the commit of SOURCE_DIR that
# the programs are built from (`git rev-parse`, 12 digits or more), with "-dirty" when tracked
# files differ from it, or "unknown" when SOURCE_DIR is not the top of a git checkout (a tarball,
# also one unpacked inside another repository, whose commit would say nothing of this tree). Run
# at every build; the file is rewritten only when the text changes, so a build after a commit
# recompiles this one small file.
#   cmake -DSOURCE_DIR=<tree> -DOUTPUT=<file.cpp> -P build_commit.cmake
set(commit "unknown")
find_package(Git QUIET)
if(GIT_FOUND)
  # --no-optional-locks: a status run by a build must not hold the index's lock while the user
  # commits.
  set(git "${GIT_EXECUTABLE}" --no-optional-locks -C "${SOURCE_DIR}")
  execute_process(COMMAND ${git} rev-parse --show-toplevel
    OUTPUT_VARIABLE top OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE failed ERROR_QUIET)
  file(REAL_PATH "${SOURCE_DIR}" source)
  if(NOT failed AND top)
    file(REAL_PATH "${top}" top)
  endif()
  if(NOT failed AND top STREQUAL source)
    execute_process(COMMAND ${git} rev-parse --short=12 HEAD
      OUTPUT_VARIABLE head OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE failed ERROR_QUIET)
    if(NOT failed AND head)
      set(commit "${head}")
      execute_process(COMMAND ${git} status --porcelain --untracked-files=no
        OUTPUT_VARIABLE changes RESULT_VARIABLE failed ERROR_QUIET)
      if(NOT failed AND changes)
        string(APPEND commit "-dirty")
      endif()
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
