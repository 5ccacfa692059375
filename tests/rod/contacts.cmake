# Tests of the rod contacts (issue 6): geometry, broad phase, and the contact handler alone and in
# the simulator. Included from tests/rod/CMakeLists.txt.
warmstart_add_test(NAME contact_geometry_test SOURCES contact_geometry_test.cc LIBRARIES rod)
warmstart_add_test(NAME spatial_hash_test SOURCES spatial_hash_test.cc LIBRARIES rod)
warmstart_add_test(NAME rod_contacts_test SOURCES rod_contacts_test.cc LIBRARIES rod)
