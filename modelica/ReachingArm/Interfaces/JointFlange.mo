within ReachingArm.Interfaces;
connector JointFlange "Revolute joint: relative angle (potential) and torque (flow, positive into the component)"
  Real phi(unit = "rad") "Relative joint angle";
  flow Real tau(unit = "N.m") "Torque applied by the connection to the component";
end JointFlange;
