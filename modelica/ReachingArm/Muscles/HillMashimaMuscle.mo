within ReachingArm.Muscles;
model HillMashimaMuscle "Contractile element with the Hill-Mashima force-velocity law (Eq. 12-13)"
  parameter Real l0(unit = "m", min = 0) = 0.1 "Intrinsic rest length";
  parameter Real c0(unit = "N.s/m", min = 0) = 0.2 "Intrinsic viscosity";
  parameter Real bRate(unit = "1/s", min = 1e-9) = 0.9 "Rate constant b per unit rest length, b = bRate*l0 (Mashima et al. 1972: b = 0.9 l0, per second)";
  ReachingArm.Interfaces.RealInput abar(unit = "N") "Control input abar = f0*alpha; negative values are clamped to 0" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {0, 110}, rotation = 270)));
  ReachingArm.Interfaces.RealInput vm(unit = "m/s") "Shortening velocity of the path (positive when the muscle shortens)" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-110, -60})));
  ReachingArm.Interfaces.MusclePort port "Muscle path the element pulls on" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-100, 0})));
  Real a(unit = "N") "Input clamped to a >= 0: a muscle can only pull (Fig. 3)";
  Real l(unit = "m") "Muscle length";
  Real p(unit = "1") "Velocity factor p = b/(b + |vm|), 0 < p <= 1";
  Real c(unit = "s/m") "Force-velocity coefficient: 0.25/b shortening, 2.25/b lengthening";
  Real F(unit = "N") "Contractile force";
  Real damping(unit = "N.s/m") "Damping coefficient p (a c + c0): F = p a - damping*vm, one diagonal entry of P (A C + C0) in Eq. (39)";
protected
  parameter Real b(unit = "m/s") = bRate*l0 "Rate constant of energy liberation";
equation
  a = if abar > 0 then abar else 0.0;
  l = port.l;
  p = b/(b + abs(vm));
  c = if vm >= 0 then 0.25/b else 2.25/b;
  F = p*(a - (a*c + c0)*vm);
  damping = p*(a*c + c0);
  port.f = -F;
  annotation(Icon(coordinateSystem(extent = {{-100, -100}, {100, 100}}), graphics = {Rectangle(extent = {{-100, 100}, {100, -100}}, lineColor = {0, 0, 0}, fillColor = {255, 255, 255}, fillPattern = FillPattern.Solid), Ellipse(extent = {{-70, 30}, {70, -30}}, lineColor = {200, 0, 0}, fillColor = {255, 170, 170}, fillPattern = FillPattern.Solid), Text(extent = {{-150, 150}, {150, 110}}, textString = "%name", textColor = {0, 0, 255})}));
end HillMashimaMuscle;
