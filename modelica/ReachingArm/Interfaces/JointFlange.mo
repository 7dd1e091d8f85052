within ReachingArm.Interfaces;
connector JointFlange "Revolute joint: relative angle (potential) and torque (flow, positive into the component)"
  Real phi(unit = "rad") "Relative joint angle";
  flow Real tau(unit = "N.m") "Torque applied by the connection to the component";
  annotation(Icon(coordinateSystem(extent = {{-100, -100}, {100, 100}}), graphics = {Ellipse(extent = {{-100, 100}, {100, -100}}, lineColor = {64, 64, 64}, fillColor = {192, 192, 192}, fillPattern = FillPattern.Solid)}));
end JointFlange;
