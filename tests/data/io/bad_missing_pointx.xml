<?xml version="1.0" encoding="UTF-8"?>
<DRPPlan xmlns="http://www.iredes.org/xml/DrillRig" xmlns:IR="http://www.iredes.org/xml">
  <DrillPlan>
    <Hole>
      <HoleId>H1</HoleId>
      <StartPoint><IR:PointX>40.0</IR:PointX><IR:PointY>30.0</IR:PointY><IR:PointZ>250.0</IR:PointZ></StartPoint>
      <EndPoint><IR:PointX>40.0</IR:PointX><IR:PointY>30.0</IR:PointY><IR:PointZ>235.0</IR:PointZ></EndPoint>
    </Hole>
    <Hole>
      <HoleId>H2</HoleId>
      <StartPoint><IR:PointY>46.0</IR:PointY><IR:PointZ>250.0</IR:PointZ></StartPoint>
      <EndPoint><IR:PointX>40.0</IR:PointX><IR:PointY>46.0</IR:PointY><IR:PointZ>235.0</IR:PointZ></EndPoint>
    </Hole>
  </DrillPlan>
</DRPPlan>
