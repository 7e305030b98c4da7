# Build-time script: writes OUT (a header defining JAMVIB_GIT_COMMIT) from the source tree's
# git commit, "+dirty" when the work tree differs from it, "unknown" outside a checkout.
# configure_file rewrites OUT only when the text changes, so an unchanged commit rebuilds nothing.
execute_process(COMMAND git -C ${SRC} rev-parse --short=12 HEAD
                OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE rc)
if(rc OR NOT commit)
  set(commit "unknown")
else()
  execute_process(COMMAND git -C ${SRC} status --porcelain --untracked-files=no
                  OUTPUT_VARIABLE changes ERROR_QUIET)
  if(changes)
    string(APPEND commit "+dirty")
  endif()
endif()
file(WRITE ${OUT}.in "#pragma once\n#define JAMVIB_GIT_COMMIT \"@commit@\"\n")
configure_file(${OUT}.in ${OUT} @ONLY)
