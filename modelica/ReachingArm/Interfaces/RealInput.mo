within ReachingArm.Interfaces;
connector RealInput = input Real "'input Real' as connector, as Modelica.Blocks.Interfaces.RealInput" annotation(defaultComponentName = "u", Icon(coordinateSystem(extent = {{-100, -100}, {100, 100}}), graphics = {Polygon(points = {{-100, 100}, {100, 0}, {-100, -100}, {-100, 100}}, lineColor = {0, 0, 127}, fillColor = {0, 0, 127}, fillPattern = FillPattern.Solid)}));
