within LayerTests;
model BoundParameters "A spring whose rest length follows a joint angle, as a muscle's l0 = f(theta0)"
  parameter Real r(unit = "m") = 0.05 "Proximal insertion distance";
  parameter Real s(unit = "m") = 0.25 "Distal insertion distance";
  parameter Real theta0(unit = "rad") = 0.5 "Joint angle at which the spring is at rest";
  parameter Real l0(unit = "m") = sqrt(r^2 + s^2 - 2*r*s*cos(theta0)) "Rest length: the spring's length at theta0";
  parameter Real k(unit = "N/m") = 100 "Stiffness";
  parameter Real m(unit = "kg") = 1 "Mass";
  parameter Real d(unit = "N.s/m") = 2*sqrt(k*m) "Damping (critical by default)";
  // 1*l0: pymoca 0.12 cannot flatten a bare parameter name inside an array binding
  parameter Real lengths[2](each unit = "m") = {1*l0, l0 + s} "Lengths derived from a bound parameter";
protected
  parameter Real restLength(unit = "m") = 1*l0 "Alias of l0, as the arm's component modifiers use";
public
  input Real f(unit = "N") "External force";
  output Real stretch(unit = "m") "Spring stretch x - l0";
  output Real span(unit = "m") "lengths[2] - lengths[1]";
  Real x(unit = "m", start = l0, fixed = true) "Spring length, starts at rest";
  Real v(unit = "m/s", start = 0, fixed = true) "Lengthening velocity";
equation
  der(x) = v;
  m*der(v) = f - k*(x - restLength) - d*v;
  stretch = x - l0;
  span = lengths[2] - lengths[1];
end BoundParameters;
