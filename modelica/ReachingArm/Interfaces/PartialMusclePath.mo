within ReachingArm.Interfaces;
partial model PartialMusclePath "Straight muscle path between two attachment points: the connection to its contractile element and where it lies"
  ReachingArm.Interfaces.MusclePort port "Connection to the contractile element: path length and tension" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {100, 0})));
  ReachingArm.Interfaces.RealInput eProximal[2](each unit = "1") "Unit vector along the link the origin is attached to, towards the (first) joint" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-110, -50})));
  ReachingArm.Interfaces.RealInput eDistal[2](each unit = "1") "Unit vector along the link the insertion is attached to, away from the (last) joint" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-110, -80})));
  ReachingArm.Interfaces.RealOutput vm(unit = "m/s") "Shortening velocity, positive when the muscle shortens (Eq. 2)" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {110, -60})));
  Real l(unit = "m") "Path length, Eq. (1)";
  Real origin[2](each unit = "m") "Attachment point on the proximal side";
  Real insertion[2](each unit = "m") "Attachment point on the distal side";
equation
  port.l = l;
  annotation(Documentation(info = "<html><p>Base of the muscle paths, in the manner of Modelica.Mechanics.Rotational.Interfaces.PartialCompliant: a path extends it with the joint flanges it spans, its length l of Eq. (1), its moment arms and the torques it applies, and the shortening velocity vm from the joint velocities.</p></html>"), Icon(coordinateSystem(extent = {{-100, -100}, {100, 100}}), graphics = {Rectangle(extent = {{-100, 100}, {100, -100}}, lineColor = {0, 0, 0}, fillColor = {255, 255, 255}, fillPattern = FillPattern.Solid), Line(points = {{-60, -30}, {40, 10}}, color = {200, 0, 0}, thickness = 0.5), Text(extent = {{-150, 150}, {150, 110}}, textString = "%name", textColor = {0, 0, 255})}));
end PartialMusclePath;
