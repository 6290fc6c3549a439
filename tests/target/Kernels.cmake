# The generated kernels the target images use, shared by the host side
# (which generates them) and the cross build (which compiles them). Names:
# <model>_<precision>_h<max humans>.
# dsarl_student: the distilled DSARL the board runs (weights/dsarl_student_invisible.json), q16 only.
set(DSARL_TARGET_MODELS dsarl sarl dsarl_student)
set(DSARL_TARGET_PRECISIONS q16 q8w16)
set(DSARL_TARGET_PRECISIONS_dsarl_student q16)
set(DSARL_TARGET_FOOTPRINT_HUMANS 8 16 32)
# Observations per model bundled into the test images (>= 200 asked).
set(DSARL_TARGET_OBSERVATIONS 200)
set(DSARL_TARGET_KERNELS "")
set(DSARL_TARGET_TEST_KERNELS "")
# dsarl_target_precisions(<model> <out var>): the precisions a model's kernels are made in.
function(dsarl_target_precisions model out)
  if(DEFINED DSARL_TARGET_PRECISIONS_${model})
    set(${out} ${DSARL_TARGET_PRECISIONS_${model}} PARENT_SCOPE)
  else()
    set(${out} ${DSARL_TARGET_PRECISIONS} PARENT_SCOPE)
  endif()
endfunction()
foreach(model IN LISTS DSARL_TARGET_MODELS)
  dsarl_target_precisions(${model} precisions)
  foreach(precision IN LISTS precisions)
    list(APPEND DSARL_TARGET_TEST_KERNELS ${model}_${precision}_h16)
    foreach(humans IN LISTS DSARL_TARGET_FOOTPRINT_HUMANS)
      list(APPEND DSARL_TARGET_KERNELS ${model}_${precision}_h${humans})
    endforeach()
  endforeach()
endforeach()
set(DSARL_TARGET_BENCH_KERNELS dsarl_q16_h16 dsarl_q8w16_h16 dsarl_student_q16_h16)
# The float32 kernel (`dsarl codegen --precision float`): instruction counts only.
set(DSARL_TARGET_FLOAT_KERNELS dsarl_float_h16)

# dsarl_target_kernel_model(<kernel> <out var>): the model of a kernel name.
function(dsarl_target_kernel_model kernel out)
  string(REGEX REPLACE "_(q16|q8w16|float)_h.*$" "" m ${kernel})
  set(${out} ${m} PARENT_SCOPE)
endfunction()
