# Contacts of the rod simulator (issue 6): segment geometry, the spatial-hash broad phase and the
# RodContactHandler. Included from adapters/rod/CMakeLists.txt.
target_sources(rod PRIVATE src/contact_geometry.cc src/spatial_hash.cc src/rod_contacts.cc)
