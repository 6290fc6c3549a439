# cmake -DQEMU=... -DMACHINE=mps2-an386 -DELF=x.elf -DEXPECTED=expected.txt -DMIN_DECISIONS=200 -P run_qemu_compare.cmake
# Runs an on-target test image under QEMU (semihosting) and requires its
# "decision" lines to equal, byte for byte, the host build's for the same
# observations, and at least MIN_DECISIONS of them.
foreach(v QEMU MACHINE ELF EXPECTED MIN_DECISIONS)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "run_qemu_compare.cmake: -D${v}=... missing")
  endif()
endforeach()
execute_process(
  COMMAND ${QEMU} -M ${MACHINE} -nographic -monitor none -serial none
          -semihosting-config enable=on,target=native -kernel ${ELF}
  OUTPUT_VARIABLE out ERROR_VARIABLE out RESULT_VARIABLE rc TIMEOUT 800)  # semihosting writes to stderr
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${ELF} on ${MACHINE}: exit status ${rc}\n${out}")
endif()
string(REGEX MATCHALL "decision [^\n]*" got "${out}")
file(STRINGS ${EXPECTED} expected REGEX "^decision ")
list(LENGTH got n_got)
list(LENGTH expected n_expected)
if(n_expected LESS MIN_DECISIONS)
  message(FATAL_ERROR "${EXPECTED}: ${n_expected} decisions, fewer than ${MIN_DECISIONS}")
endif()
if(NOT n_got EQUAL n_expected)
  message(FATAL_ERROR "${ELF} on ${MACHINE}: ${n_got} decisions, the host build has ${n_expected}")
endif()
math(EXPR last "${n_expected} - 1")
foreach(i RANGE ${last})
  list(GET got ${i} g)
  list(GET expected ${i} e)
  if(NOT g STREQUAL e)
    message(FATAL_ERROR "${ELF} on ${MACHINE}: line ${i} differs from the host build\n target: ${g}\n host:   ${e}")
  endif()
endforeach()
string(REGEX MATCH "stack_bytes [0-9]+" stack "${out}")
message(STATUS "${MACHINE}: ${n_got} decisions bit-identical to the host build (${stack})")
