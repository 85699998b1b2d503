<?xml version="1.0" encoding="UTF-8"?>
<DrillPlan xmlns="http://www.iredes.org/xml/DrillRig">
  <Hole><HoleId>H1</HoleId></Hole>
</DrillPlan>
