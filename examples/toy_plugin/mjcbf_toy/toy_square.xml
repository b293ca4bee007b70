<!-- Same joints, actuators and collision sphere as mjcbf's disc agent, plus a
     square plate that never collides (contype = conaffinity = 0). -->
<mujoco model="toy_square">
  <worldbody>
    <body name="body">
      <joint name="x" type="slide" axis="1 0 0" damping="0" armature="0" limited="false"/>
      <joint name="y" type="slide" axis="0 1 0" damping="0" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>
      <geom name="collision" type="sphere" size="0.5" contype="1" conaffinity="1"
            condim="1" margin="0" gap="0" rgba="0.2 0.4 0.8 1"/>
      <geom name="plate" type="box" size="0.35 0.35 0.02" pos="0 0 0.52" contype="0"
            conaffinity="0" rgba="0.9 0.9 0.2 1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="ax" joint="x" gear="1" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="ay" joint="y" gear="1" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
