drumlab_add_test(cli_test SOURCES cli_test.cpp LIBS drumlab::core)
add_dependencies(cli_test drumlab)
drumlab_add_test(cli_import_test SOURCES import_contract_test.cpp LIBS drumlab::thermography drumlab::core)
add_dependencies(cli_import_test drumlab)
# simulate --resume: kills drumlab processes and resumes them, so it runs the executable.
drumlab_add_test(cli_resume_test SOURCES resume_test.cpp LIBS drumlab::h5 drumlab::core nlohmann_json::nlohmann_json)
add_dependencies(cli_resume_test drumlab)
