# The Blender add-on in Debian's Blender 3.4, headless (smooth_operator_test.py): installed from
# the zip the build makes into a scratch user folder, run on a real posefair-server. Skipped
# with a message where blender is missing (scripts/setup.sh installs it).
if(TARGET posefair_blender_zip)
  set(user ${CMAKE_CURRENT_BINARY_DIR}/blender-user)
  add_test(NAME BlenderAddonTest
           COMMAND sh -c "command -v blender >/dev/null || { echo 'blender is not installed (apt-get install blender): skipped'; exit 77; }; rm -rf '${user}' && exec blender -b --factory-startup --python-exit-code 1 --python '${CMAKE_CURRENT_SOURCE_DIR}/smooth_operator_test.py' -- '${POSEFAIR_BLENDER_ZIP}' '$<TARGET_FILE:posefair-server>'")
  set_tests_properties(BlenderAddonTest PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 ENVIRONMENT
    "BLENDER_USER_SCRIPTS=${user}/scripts;BLENDER_USER_CONFIG=${user}/config")
endif()
