within ReachingArm.Interfaces;
connector RealOutput = output Real "'output Real' as connector, as Modelica.Blocks.Interfaces.RealOutput";
