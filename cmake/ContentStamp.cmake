# dsarl_content_stamp(<file> <out var>): sets <out var> to a stamp file in
# the build tree whose mtime changes when <file>'s content changes, and only
# then. Rules that read a weights file depend on its stamp, not the file.
# Why: git does not keep mtimes. A `git mv` or checkout can put another model
# at a path with an older mtime than the kernels already generated from it,
# and a rule keyed on the file's mtime keeps those stale kernels.
# The stamp holds the file's SHA-256. Its target runs on every build (hashing
# a weights file takes milliseconds), and Ninja's restat skips the dependent
# rules when the hash has not changed.
set(DSARL_CONTENT_STAMP_SCRIPT ${CMAKE_CURRENT_LIST_DIR}/content_stamp.cmake)

function(dsarl_content_stamp file out)
  file(RELATIVE_PATH rel ${CMAKE_SOURCE_DIR} ${file})
  string(MAKE_C_IDENTIFIER "${rel}" id)
  set(stamp ${CMAKE_BINARY_DIR}/content_stamps/${id}.sha256)
  if(NOT TARGET dsarl_stamp_${id})
    add_custom_target(dsarl_stamp_${id}
      COMMAND ${CMAKE_COMMAND} -DIN=${file} -DOUT=${stamp} -P ${DSARL_CONTENT_STAMP_SCRIPT}
      BYPRODUCTS ${stamp}
      VERBATIM)
  endif()
  set(${out} ${stamp} PARENT_SCOPE)
endfunction()
