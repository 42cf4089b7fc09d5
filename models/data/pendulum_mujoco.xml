<!--
  Double inverted pendulum on a cart, MuJoCo MJCF.
  Parameters: Bogdanov, "Optimal control of a double inverted pendulum on a cart", OGI technical
  report CSE-04-006, 2004, Sec. 2 (the same set as cosim.models.pendulum.PendulumParams):
  cart m0 = 1.5 kg; uniform rods m1 = 0.5 kg, L1 = 0.5 m and m2 = 0.75 kg, L2 = 0.75 m; g = 9.8 m/s^2.
  Rod inertia about its centre (hinge axis y): m L^2 / 12 = 0.0104167 and 0.0351563 kg m^2.
  Coordinates: joint "cart" = cart position x (m); hinge "hinge1" = theta1, the lower link's angle
  from upright (rad, positive tips the link towards +x, as in Bogdanov); hinge "hinge2" = the upper
  link's angle relative to the lower one, theta2 - theta1.  Bogdanov's absolute theta2, its rate
  and acceleration are sensors: tendonpos/tendonvel of the fixed tendon hinge1 + hinge2 (a fixed
  tendon without stiffness, damping or limits applies no force) and frameangacc of link2 (element
  1 = about y).  Springs, dampers, armature and friction are zero here (the reduced model's
  physics); scenarios set them through the FMU parameters <joint>.stiffness, .damping, ...
  Integrator RK4 with a 1 ms step (the step the equality test with cosim's pendulum FMU uses).
-->
<mujoco model="pendulum_mujoco">
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.8">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="cart">
      <joint name="cart" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="1.5" diaginertia="0.01 0.01 0.01"/>
      <geom type="box" size="0.15 0.1 0.05" contype="0" conaffinity="0"/>
      <body name="link1">
        <joint name="hinge1" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0.25" mass="0.5" diaginertia="0.010416666666666666 0.010416666666666666 1e-6"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.5" size="0.02" contype="0" conaffinity="0"/>
        <body name="link2" pos="0 0 0.5">
          <joint name="hinge2" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 0.375" mass="0.75" diaginertia="0.03515625 0.03515625 1e-6"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.75" size="0.02" contype="0" conaffinity="0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="theta2_abs">
      <joint joint="hinge1" coef="1"/>
      <joint joint="hinge2" coef="1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="force" joint="cart" gear="1"/>
  </actuator>
  <sensor>
    <tendonpos name="theta2" tendon="theta2_abs"/>
    <tendonvel name="omega2" tendon="theta2_abs"/>
    <frameangacc name="alpha2" objtype="body" objname="link2"/>
  </sensor>
</mujoco>
