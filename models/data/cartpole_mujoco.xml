<!--
  Cart-pole, MuJoCo MJCF: a cart on a rail (slide joint "cart", m) carrying a uniform rod (hinge
  "pole", rad from upright, positive tips the rod towards +x), pushed by a horizontal force on the
  cart (motor "push", N, limited to +-20 N by ctrlrange; `cosim wrap mujoco` declares that range
  as the input's min/max).  Cart M = 1.0 kg; rod m = 0.2 kg, length l = 0.6 m, inertia about its
  centre m l^2 / 12 = 0.006 kg m^2; g = 9.81 m/s^2; no friction, damping or contacts.
  Used by scenarios/cartpole_mujoco_lqr.toml and tests/test_fmu_reduced_model.py.
-->
<mujoco model="cartpole_mujoco">
  <option timestep="0.002" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="cart">
      <joint name="cart" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.01 0.01 0.01"/>
      <geom type="box" size="0.15 0.1 0.05" contype="0" conaffinity="0"/>
      <body name="pole">
        <joint name="pole" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0.3" mass="0.2" diaginertia="0.006 0.006 1e-6"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.6" size="0.02" contype="0" conaffinity="0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="push" joint="cart" gear="1" ctrllimited="true" ctrlrange="-20 20"/>
  </actuator>
</mujoco>
