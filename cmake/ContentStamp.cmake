# dsarl_content_stamp(<file> <out var>): sets <out var> to a stamp file in
# the build tree whose mtime changes when <file>'s content changes, and only
# then, and <out var>_target to the target that writes it. Rules that read a
# weights file depend on its stamp, not the file, and the targets that hold
# those rules depend on <out var>_target (add_dependencies).
# Why: git does not keep mtimes. A `git mv` or checkout can put another model
# at a path with an older mtime than the kernels already generated from it,
# and a rule keyed on the file's mtime keeps those stale kernels.
# The stamp holds the file's SHA-256. Its target runs on every build (hashing
# a weights file takes milliseconds), and Ninja's restat skips the dependent
# rules when the hash has not changed.
# Why the add_dependencies: one file's stamp target is made where the file is
# first stamped (tests/, say) and reused elsewhere (bench/). Ninja orders a
# rule after whatever writes its inputs anywhere in the project; Makefiles
# know only their own directory and stop with "No rule to make target" unless
# the consuming target depends on the stamp target.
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
  set(${out}_target dsarl_stamp_${id} PARENT_SCOPE)
endfunction()
