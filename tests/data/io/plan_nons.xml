<?xml version="1.0" encoding="UTF-8"?>
<!-- The same kind of plan without namespaces; PointX is the easting here (axis order en). -->
<DRPPlan>
  <DrillPlan>
    <Hole>
      <HoleId>A1</HoleId>
      <HoleName>A1</HoleName>
      <StartPoint><PointX>30</PointX><PointY>40</PointY><PointZ>100</PointZ></StartPoint>
      <EndPoint><PointX>30</PointX><PointY>40</PointY><PointZ>88</PointZ></EndPoint>
    </Hole>
    <Hole>
      <HoleId>A2</HoleId>
      <HoleName>A2</HoleName>
      <StartPoint><PointX>46</PointX><PointY>40</PointY><PointZ>100</PointZ></StartPoint>
      <EndPoint><PointX>46</PointX><PointY>40</PointY><PointZ>86.5</PointZ></EndPoint>
    </Hole>
    <Hole>
      <HoleId>A3</HoleId>
      <HoleName>A3</HoleName>
      <StartPoint><PointX>62</PointX><PointY>40</PointY><PointZ>100</PointZ></StartPoint>
      <EndPoint><PointX>62</PointX><PointY>40</PointY><PointZ>85</PointZ></EndPoint>
    </Hole>
  </DrillPlan>
</DRPPlan>
