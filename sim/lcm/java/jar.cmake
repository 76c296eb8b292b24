# Compiles the lcm-gen'd Java sources under SRC against LCM_JAR into CLASSES and packs them into OUT
# (a script: the generated file names are known only after lcm-gen ran). Written to OUT.tmp, then renamed.
file(GLOB_RECURSE sources "${SRC}/*.java")
if(NOT sources)
  message(FATAL_ERROR "lcm-gen --java wrote no sources under ${SRC}")
endif()
execute_process(COMMAND "${JAVAC}" -nowarn -encoding UTF-8 -cp "${LCM_JAR}" -d "${CLASSES}" ${sources}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "javac failed on the generated LCM types")
endif()
execute_process(COMMAND "${JAR}" cf "${OUT}.tmp" -C "${CLASSES}" . RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "jar failed")
endif()
file(RENAME "${OUT}.tmp" "${OUT}")
