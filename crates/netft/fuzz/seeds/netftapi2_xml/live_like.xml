<?xml version="1.0" encoding="utf-8"?>
<netft>
  <prodname>Net F/T</prodname>
  <setcfgsel>0</setcfgsel>
  <cfgnam>Config 1</cfgnam>
  <cfgcpf>1000000</cfgcpf>
  <cfgcpt>1000000</cfgcpt>
  <cfgfu>2</cfgfu>
  <cfgtu>3</cfgtu>
  <scfgfu>N</scfgfu>
  <scfgtu>Nm</scfgtu>
  <cfgmr>145;145;290;5;5;5</cfgmr>
  <cfgtfx>0;0;0;0;0;0</cfgtfx>
  <scfgtdu>mm</scfgtdu>
  <scfgtau>degrees</scfgtau>
  <setuserfilter>0</setuserfilter>
  <setbias>0;0;0;0;0;0</setbias>
  <comrdte>1</comrdte>
  <comrdtrate>1000</comrdtrate>
  <comrdtbsiz>1</comrdtbsiz>
  <runstat>0x00000000</runstat>
  <runrate>7000</runrate>
  <runft>12;-3;40;1;0;2</runft>
</netft>
