within LayerTests;
model Ranges "An oscillator whose parameters and input declare ranges, as Modelica's min and max"
  parameter Real m(unit = "kg", min = 0) = 1 "Mass (a min only)";
  parameter Real zeta(unit = "1", min = 0, max = 1) = 0.5 "Damping ratio (min and max)";
  parameter Real offset(unit = "m", max = 2) = 0.5 "Output offset (a max only)";
  parameter Real k[2](each unit = "N/m", each min = 0) = {100, 50} "Spring stiffnesses (each min)";
  parameter Real gap(unit = "m", min = 0) = offset - 0.25 "Bound to offset, below its min when offset < 0.25";
  parameter Real free(unit = "m") = 3 "No declared range";
  input Real f(unit = "N", min = -10, max = 10) "Force, at most 10 N either way";
  output Real y(unit = "m") "x + offset + gap + free";
  Real x(unit = "m", start = 0, fixed = true) "Position";
  Real v(unit = "m/s", start = 0, fixed = true) "Velocity";
equation
  der(x) = v;
  m*der(v) = f - (k[1] + k[2])*x - 2*zeta*sqrt((k[1] + k[2])*m)*v;
  y = x + offset + gap + free;
end Ranges;
