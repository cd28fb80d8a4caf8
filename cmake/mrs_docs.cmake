# Man pages (mrsusp(1) and mrsusp-COMMAND(1)) and bash completion, generated
# at build time from the built CLI's --help texts (man/gen_man.sh,
# completion/gen_completion.sh), so neither can drift from the options the
# binary takes; installed where man(1) and bash-completion look:
# share/man/man1 and share/bash-completion/completions/mrsusp.
option(MRS_DOCS "Generate and install the man pages and bash completion (runs the built CLI)" ON)
if(NOT MRS_DOCS OR CMAKE_CROSSCOMPILING)
  return()
endif()
find_program(MRS_SH sh REQUIRED)
set(MRS_MAN_DIR ${PROJECT_BINARY_DIR}/man)
# One page per command the binary lists, whatever they are: the folder is
# made whole each time (mrsusp.1 stands for it) and installed as it is.
set(MRS_MAN_PAGES ${MRS_MAN_DIR}/mrsusp.1)
add_custom_command(OUTPUT ${MRS_MAN_PAGES}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${MRS_MAN_DIR}
  COMMAND ${MRS_SH} ${PROJECT_SOURCE_DIR}/man/gen_man.sh $<TARGET_FILE:mrsusp_cli> ${MRS_MAN_DIR}
  DEPENDS mrsusp_cli ${PROJECT_SOURCE_DIR}/man/gen_man.sh ${PROJECT_SOURCE_DIR}/man/help2man.awk
  COMMENT "Man pages from mrsusp --help" VERBATIM)
set(MRS_COMPLETION ${PROJECT_BINARY_DIR}/completion/mrsusp)
add_custom_command(OUTPUT ${MRS_COMPLETION}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/completion
  COMMAND ${MRS_SH} ${PROJECT_SOURCE_DIR}/completion/gen_completion.sh
          $<TARGET_FILE:mrsusp_cli> ${MRS_COMPLETION}
  DEPENDS mrsusp_cli ${PROJECT_SOURCE_DIR}/completion/gen_completion.sh
          ${PROJECT_SOURCE_DIR}/completion/help2opts.awk
  COMMENT "Bash completion from mrsusp --help" VERBATIM)
add_custom_target(mrsusp_docs ALL DEPENDS ${MRS_MAN_PAGES} ${MRS_COMPLETION})
install(DIRECTORY ${MRS_MAN_DIR}/ DESTINATION ${CMAKE_INSTALL_MANDIR}/man1
        FILES_MATCHING PATTERN "*.1")
install(FILES ${MRS_COMPLETION} DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions)
