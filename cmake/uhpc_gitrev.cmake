# Run by the build (cmake -P) before the core library compiles, so that the revision compiled
# into uhpc_git_revision() is the source tree's state at build time, not at configure time.
# In:  SRC (source tree), OUT (header to write), REV (fixed revision; empty = ask git).
# The header is rewritten only when the revision changed: an unchanged tree recompiles nothing.
set(rev "${REV}")
if(NOT rev)
  # only when SRC itself is the top of a git tree (not a tarball unpacked inside another repo)
  execute_process(COMMAND git rev-parse --show-toplevel WORKING_DIRECTORY "${SRC}"
                  OUTPUT_VARIABLE top OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET
                  RESULT_VARIABLE rc)
  if(rc EQUAL 0)
    get_filename_component(top "${top}" REALPATH)
    get_filename_component(src "${SRC}" REALPATH)
    if(top STREQUAL src)
      # vX.Y.Z on a release tag, vX.Y.Z-N-gHASH after it, HASH before any tag; -dirty when
      # tracked files differ from the commit
      execute_process(COMMAND git describe --tags --always --dirty --match "v[0-9]*"
                      WORKING_DIRECTORY "${SRC}" OUTPUT_VARIABLE rev
                      OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    endif()
  endif()
endif()
if(NOT rev)
  set(rev unknown)
endif()
file(CONFIGURE OUTPUT "${OUT}" CONTENT "#define UHPC_GIT_REV \"${rev}\"\n" @ONLY)
