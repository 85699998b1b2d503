<?xml version="1.0" encoding="UTF-8"?>
<!-- A small IREDES drill plan, Epiroc style: PointX is the northing, PointY the easting (axis order ne). -->
<DRPPlan xmlns="http://www.iredes.org/xml/DrillRig" xmlns:IR="http://www.iredes.org/xml" IRVersion="V 1.0" IRDownwCompat="V 1.0" DRPPlanDownwCompat="V 1.0" DRPPlanVersion="V 1.0">
  <IR:GenHead>
    <IR:FileCreateDate>2026-03-02T07:15:00</IR:FileCreateDate>
    <IR:IRversion DownwCompat="V 1.0">V 1.0</IR:IRversion>
  </IR:GenHead>
  <IR:PlanId>B4</IR:PlanId>
  <IR:PlanName>Bench 4 test pattern</IR:PlanName>
  <DrillPlan>
    <NumberOfHoles>4</NumberOfHoles>
    <Hole>
      <HoleId>H1</HoleId>
      <HoleName>1</HoleName>
      <StartPoint><IR:PointX>40.0</IR:PointX><IR:PointY>30.0</IR:PointY><IR:PointZ>250.0</IR:PointZ></StartPoint>
      <EndPoint><IR:PointX>40.0</IR:PointX><IR:PointY>30.0</IR:PointY><IR:PointZ>235.0</IR:PointZ></EndPoint>
      <TypeOfHole>Production</TypeOfHole>
      <DrillBitDia>229</DrillBitDia>
    </Hole>
    <Hole>
      <HoleId>H2</HoleId>
      <HoleName>2</HoleName>
      <StartPoint><IR:PointX>40.0</IR:PointX><IR:PointY>46.0</IR:PointY><IR:PointZ>250.5</IR:PointZ></StartPoint>
      <EndPoint><IR:PointX>40.0</IR:PointX><IR:PointY>46.0</IR:PointY><IR:PointZ>234.5</IR:PointZ></EndPoint>
      <TypeOfHole>Production</TypeOfHole>
      <DrillBitDia>229</DrillBitDia>
    </Hole>
    <Hole>
      <HoleId>H3</HoleId>
      <HoleName>3</HoleName>
      <StartPoint><IR:PointX>56.0</IR:PointX><IR:PointY>30.0</IR:PointY><IR:PointZ>250.0</IR:PointZ></StartPoint>
      <EndPoint><IR:PointX>59.0</IR:PointX><IR:PointY>30.0</IR:PointY><IR:PointZ>246.0</IR:PointZ></EndPoint>
      <TypeOfHole>Production</TypeOfHole>
      <DrillBitDia>229</DrillBitDia>
    </Hole>
    <Hole>
      <HoleId>H4</HoleId>
      <HoleName>4</HoleName>
      <StartPoint><IR:PointX>56.0</IR:PointX><IR:PointY>46.0</IR:PointY><IR:PointZ>249.0</IR:PointZ></StartPoint>
      <EndPoint><IR:PointX>56.0</IR:PointX><IR:PointY>46.0</IR:PointY><IR:PointZ>234.0</IR:PointZ></EndPoint>
      <TypeOfHole>Production</TypeOfHole>
      <DrillBitDia>229</DrillBitDia>
    </Hole>
  </DrillPlan>
  <IR:GenTrailer>
    <IR:FileCloseDate>2026-03-02T07:15:00</IR:FileCloseDate>
    <IR:ChkSum> </IR:ChkSum>
  </IR:GenTrailer>
</DRPPlan>
