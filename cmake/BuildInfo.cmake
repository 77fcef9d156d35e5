# cmake -DSRC=<source dir> -DOUT=<file> -P BuildInfo.cmake — writes the translation unit that
# returns `git describe` of SRC (core/build_info.hpp), touching OUT only when the text changes.
execute_process(COMMAND git describe --always --dirty --tags
  WORKING_DIRECTORY ${SRC} OUTPUT_VARIABLE describe
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR describe STREQUAL "")
  set(describe "unknown")
endif()
file(CONFIGURE OUTPUT ${OUT} CONTENT
  "#include \"core/build_info.hpp\"\nconst char* core::git_describe() { return \"${describe}\"; }\n")
