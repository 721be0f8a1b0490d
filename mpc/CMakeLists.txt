# The nonlinear MPC: the OCP, the Ipopt and NLopt backends (both PRIVATE: their headers appear
# only in mpc/src/*.cpp), and the MpcController.
find_package(PkgConfig REQUIRED)
pkg_check_modules(VCM_IPOPT REQUIRED ipopt)  # its cflags carry -DHAVE_CSTDDEF, which 3.11 needs
pkg_check_modules(VCM_NLOPT REQUIRED nlopt)
vcm_module(mpc SOURCES src/ocp.cpp src/solver.cpp src/ipopt_solver.cpp src/nlopt_solver.cpp
                       src/mpc_controller.cpp src/track_model_adapter.cpp src/turn_slip_fit.cpp
                       src/forgetting_fit.cpp
           PUBLIC_DEPS vcm_core vcm_control
           PRIVATE_DEPS ${VCM_IPOPT_LINK_LIBRARIES} ${VCM_NLOPT_LINK_LIBRARIES})
target_include_directories(vcm_mpc SYSTEM PRIVATE ${VCM_IPOPT_INCLUDE_DIRS} ${VCM_NLOPT_INCLUDE_DIRS})
target_compile_options(vcm_mpc PRIVATE ${VCM_IPOPT_CFLAGS_OTHER} ${VCM_NLOPT_CFLAGS_OTHER})
