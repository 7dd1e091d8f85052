within LayerTests;
model StaticController "A static block without states: outputs from inputs through parameters"
  parameter Real k[2](each unit = "N/m") = {40.0, 25.0} "Stiffness gains";
  parameter Real ke(unit = "N") = 5.0 "Offset force";
  parameter Real gain2(unit = "N/m") = 2*k[1] "A bound parameter";
  input Real e[2](each unit = "m", each start = 0.01) "Position errors";
  output Real f[2](each unit = "N") "Forces f = ke - k e, elementwise";
  output Real fpos(unit = "N") "max(0, f[1]), an if-expression";
  output Real total(unit = "N") "gain2 e[1] + f[2]";
equation
  f[1] = ke - k[1]*e[1];
  f[2] = ke - k[2]*e[2];
  fpos = if f[1] > 0 then f[1] else 0.0;
  total = gain2*e[1] + f[2];
end StaticController;
