within ReachingArm.Interfaces;
connector RealInput = input Real "'input Real' as connector, as Modelica.Blocks.Interfaces.RealInput";
