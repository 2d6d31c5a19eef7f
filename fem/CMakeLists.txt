# nanopress_fem: the deal.II pressing solver. The only module that includes deal.II.
find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} /usr/share/cmake/deal.II)

add_library(nanopress_fem STATIC
  src/checkpoint.cc
  src/materials.cc
  src/parameters.cc
  src/solver.cc
  src/press.cc
)
target_include_directories(nanopress_fem PUBLIC include)
# deal.II's include folders, flags and libraries on this target (deal.II's own macro)...
DEAL_II_SETUP_TARGET(nanopress_fem)
target_link_libraries(nanopress_fem nanopress_common)   # plain signature, as deal.II's macro uses
# ...but its flags and definitions stay here: the macro adds them PUBLIC, which would carry
# them into every target linking nanopress_fem. The public header press.hpp includes no
# deal.II header, so the nanopress executable keeps the project's flags and only links
# deal.II (dem/ never sees deal.II at all). Targets that include deal.II headers themselves
# (test_fem) call DEAL_II_SETUP_TARGET on their own.
set_target_properties(nanopress_fem PROPERTIES INTERFACE_COMPILE_OPTIONS "" INTERFACE_COMPILE_DEFINITIONS "")

if(TARGET nanopress_constitutive)
  target_sources(nanopress_fem PRIVATE src/nanopowder_adapter.cc)
  target_link_libraries(nanopress_fem nanopress_constitutive)   # plain signature, as deal.II's macro uses
  target_compile_definitions(nanopress_fem PRIVATE NANOPRESS_FEM_WITH_CONSTITUTIVE=1)
endif()
