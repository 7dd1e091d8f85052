within ReachingArm.Interfaces;
connector MusclePort "Muscle path: length (potential) and tension (flow)"
  Real l(unit = "m") "Muscle length between its attachment points";
  flow Real f(unit = "N") "Tension, positive into the component";
  annotation(Icon(coordinateSystem(extent = {{-100, -100}, {100, 100}}), graphics = {Rectangle(extent = {{-100, 100}, {100, -100}}, lineColor = {200, 0, 0}, fillColor = {200, 0, 0}, fillPattern = FillPattern.Solid)}));
end MusclePort;
