# cmake -DIN=<file> -DOUT=<stamp> -P content_stamp.cmake: writes IN's SHA-256
# to OUT when it differs from what OUT holds, and leaves OUT (and its mtime)
# alone otherwise. See ContentStamp.cmake.
if(NOT EXISTS "${IN}")
  message(FATAL_ERROR "content stamp: ${IN} does not exist")
endif()
file(SHA256 "${IN}" hash)
set(old "")
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
endif()
if(NOT old STREQUAL hash)
  file(WRITE "${OUT}" "${hash}")
endif()
